#!/usr/bin/env bash
# Runs aonav episodes as a Slurm job array: one shard per array task, then merge.
#   sbatch --array=0-7 scripts/slurm_run.sh EPISODES.json.gz OUT_DIR [extra aonav run options...]
#   (submitted from the repository's root, or with AONAV=/path/to/aonav exported)
#   # when all tasks are done:
#   build/bin/aonav merge OUT_DIR/shard_* --out OUT_DIR/merged
# Each shard is a plain process writing OUT_DIR/shard_<i>/results.jsonl; a resubmitted task resumes.
# The shard count N is the first submission's array size (--array=0-(N-1), step 1), recorded in
# OUT_DIR/shards by its first task: a task resubmitted alone (sbatch --array=2 ...) runs shard 2 of N,
# not of 1. AONAV_SHARDS=N names it instead (needed for any other array shape, or when no task of the
# first submission has started yet); an AONAV_SHARDS that differs from OUT_DIR/shards is refused
# (exit 2), as is a task id outside 0..N-1.
#SBATCH --job-name=aonav
#SBATCH --cpus-per-task=2
#SBATCH --mem=8G
#SBATCH --time=04:00:00
set -euo pipefail
fail() {
  echo "slurm_run.sh: error: $*" >&2
  exit 2
}
[[ $# -ge 2 ]] || fail "usage: sbatch --array=0-7 scripts/slurm_run.sh EPISODES.json.gz OUT_DIR [aonav run options...]"
EPISODES="$1"
OUT="$2"
shift 2
TASK="${SLURM_ARRAY_TASK_ID:-}"
[[ "$TASK" =~ ^(0|[1-9][0-9]*)$ ]] || fail "SLURM_ARRAY_TASK_ID = '$TASK': run this with sbatch --array"
positive() { [[ "$1" =~ ^[1-9][0-9]*$ ]]; }
if [[ -n "${AONAV_SHARDS:-}" ]]; then
  positive "$AONAV_SHARDS" || fail "AONAV_SHARDS = '$AONAV_SHARDS': expected a positive integer"
  WANT="$AONAV_SHARDS"
else
  # The array's own shape: --array=0-(N-1) with step 1 names N; any other shape needs AONAV_SHARDS.
  MIN="${SLURM_ARRAY_TASK_MIN:-}" MAX="${SLURM_ARRAY_TASK_MAX:-}" N="${SLURM_ARRAY_TASK_COUNT:-}"
  if [[ "$MIN" == 0 ]] && positive "$N" && [[ "$MAX" =~ ^[0-9]+$ ]] && ((MAX + 1 == N)); then
    WANT="$N"
  else
    WANT=""  # only a recorded count can say (a task resubmitted alone, e.g. --array=2)
  fi
fi
mkdir -p "$OUT"
if [[ ! -s "$OUT/shards" ]]; then
  [[ -n "$WANT" ]] || fail "the array (--array ids ${SLURM_ARRAY_TASK_MIN:-?}-${SLURM_ARRAY_TASK_MAX:-?}, ${SLURM_ARRAY_TASK_COUNT:-?} task(s)) does not say the shard count and $OUT/shards records none: submit --array=0-(N-1) or set AONAV_SHARDS=N"
  # The first task to get here records N: ln never replaces what another task recorded first.
  echo "$WANT" >"$OUT/shards.$TASK.tmp"
  ln "$OUT/shards.$TASK.tmp" "$OUT/shards" 2>/dev/null || true
  rm -f "$OUT/shards.$TASK.tmp"
fi
COUNT="$(cat "$OUT/shards")"
positive "$COUNT" || fail "$OUT/shards holds '$COUNT', not a shard count"
if [[ -n "${AONAV_SHARDS:-}" && "$AONAV_SHARDS" != "$COUNT" ]]; then
  fail "AONAV_SHARDS = $AONAV_SHARDS, but $OUT/shards records $COUNT shards (the first submission's)"
fi
((TASK < COUNT)) || fail "task $TASK is outside the $COUNT shards $OUT/shards records (ids 0-$((COUNT - 1)))"
if [[ "$COUNT" != "${SLURM_ARRAY_TASK_COUNT:-}" ]]; then
  echo "slurm_run.sh: shard $TASK of $COUNT (the first submission's count; this array has ${SLURM_ARRAY_TASK_COUNT:-?} task(s))" >&2
fi
# sbatch runs a copy of this script from its spool folder: the binary is found from the folder the
# job was submitted in (the repository's root), unless AONAV names it.
AONAV="${AONAV:-${SLURM_SUBMIT_DIR:-$(dirname "$0")/..}/build/bin/aonav}"
exec "$AONAV" run --episodes "$EPISODES" --out "$OUT/shard_$TASK" --shard "$TASK/$COUNT" "$@"
