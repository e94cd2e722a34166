#!/usr/bin/env bash
# Runs aonav episodes as a Slurm job array: one shard per array task, then merge.
#   sbatch --array=0-7 scripts/slurm_run.sh EPISODES.json.gz OUT_DIR [extra aonav run options...]
#   (submitted from the repository's root, or with AONAV=/path/to/aonav exported)
#   # when all tasks are done:
#   build/bin/aonav merge OUT_DIR/shard_* --out OUT_DIR/merged
# Each shard is a plain process writing OUT_DIR/shard_<i>/results.jsonl; a resubmitted task resumes.
# The shard count N is the first submission's array size, recorded in OUT_DIR/shards by its first
# task: a task resubmitted alone (sbatch --array=2 ...) runs shard 2 of N, not of 1. AONAV_SHARDS=N
# names it instead (say it when no task of the first submission has started yet); an AONAV_SHARDS
# that differs from OUT_DIR/shards is refused (exit 2).
#SBATCH --job-name=aonav
#SBATCH --cpus-per-task=2
#SBATCH --mem=8G
#SBATCH --time=04:00:00
set -euo pipefail
EPISODES="$1"
OUT="$2"
shift 2
TASK="${SLURM_ARRAY_TASK_ID:?run this with sbatch --array}"
mkdir -p "$OUT"
RECORDED=""
if [[ -s "$OUT/shards" ]]; then RECORDED="$(cat "$OUT/shards")"; fi
if [[ -n "${AONAV_SHARDS:-}" ]]; then
  if [[ -n "$RECORDED" && "$RECORDED" != "$AONAV_SHARDS" ]]; then
    echo "slurm_run.sh: error: AONAV_SHARDS = $AONAV_SHARDS, but $OUT/shards records $RECORDED shards (the first submission's)" >&2
    exit 2
  fi
  COUNT="$AONAV_SHARDS"
elif [[ -n "$RECORDED" ]]; then
  COUNT="$RECORDED"
else
  COUNT="${SLURM_ARRAY_TASK_COUNT:?run this with sbatch --array}"
fi
if [[ -z "$RECORDED" ]]; then
  # The first task to get here records N; mv -n never replaces what another task recorded first.
  echo "$COUNT" >"$OUT/shards.$TASK.tmp" && mv -n "$OUT/shards.$TASK.tmp" "$OUT/shards"
  rm -f "$OUT/shards.$TASK.tmp"
  COUNT="$(cat "$OUT/shards")"
fi
if [[ "$COUNT" != "${SLURM_ARRAY_TASK_COUNT:-}" ]]; then
  echo "slurm_run.sh: shard $TASK of $COUNT (the first submission's count; this array has ${SLURM_ARRAY_TASK_COUNT:-?} task(s))" >&2
fi
# sbatch runs a copy of this script from its spool folder: the binary is found from the folder the
# job was submitted in (the repository's root), unless AONAV names it.
AONAV="${AONAV:-${SLURM_SUBMIT_DIR:-$(dirname "$0")/..}/build/bin/aonav}"
exec "$AONAV" run --episodes "$EPISODES" --out "$OUT/shard_$TASK" --shard "$TASK/$COUNT" "$@"
