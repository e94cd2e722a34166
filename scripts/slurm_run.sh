#!/usr/bin/env bash
# Runs aonav episodes as a Slurm job array: one shard per array task, then merge.
#   sbatch --array=0-7 scripts/slurm_run.sh EPISODES.json.gz OUT_DIR [extra aonav run options...]
#   (submitted from the repository's root, or with AONAV=/path/to/aonav exported)
#   # when all tasks are done:
#   build/bin/aonav merge OUT_DIR/shard_* --out OUT_DIR/merged
# Each shard is a plain process writing OUT_DIR/shard_<i>/results.jsonl; a resubmitted task resumes.
#SBATCH --job-name=aonav
#SBATCH --cpus-per-task=2
#SBATCH --mem=8G
#SBATCH --time=04:00:00
set -euo pipefail
EPISODES="$1"
OUT="$2"
shift 2
TASK="${SLURM_ARRAY_TASK_ID:?run this with sbatch --array}"
COUNT="${SLURM_ARRAY_TASK_COUNT:?run this with sbatch --array}"
# sbatch runs a copy of this script from its spool folder: the binary is found from the folder the
# job was submitted in (the repository's root), unless AONAV names it.
AONAV="${AONAV:-${SLURM_SUBMIT_DIR:-$(dirname "$0")/..}/build/bin/aonav}"
exec "$AONAV" run --episodes "$EPISODES" --out "$OUT/shard_$TASK" --shard "$TASK/$COUNT" "$@"
