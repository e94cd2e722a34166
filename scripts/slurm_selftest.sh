#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# End-to-end check of scripts/slurm_run.sh on a real single-node Slurm, for Debian 12 as root:
#   bash scripts/slurm_selftest.sh            (from anywhere; the binary is build/bin/aonav, or AONAV=...)
# It installs slurm-wlm and munge with apt-get when they are missing (nothing else on the machine
# changes: the munge key, munged, slurm.conf, slurmctld and slurmd all live in a private folder under
# /tmp, on loopback ports chosen free, and are stopped and removed on exit; the folder is kept on failure,
# or always with AONAV_SELFTEST_KEEP=1). Then it generates a split of 4 builtin apartments x 5 episodes
# with aonav's own CLI, submits slurm_run.sh as a 4-task job array (offline providers, the defaults),
# cancels task 2 while it runs (after its first row), lets the others finish, resubmits task 2 alone
# (sbatch --array=2), merges the shards with aonav merge and checks with python, independently of aonav,
# that every episode of the split has exactly one row and nothing else does.
# Progress goes to stderr; exit 0 on success, 1 with a message naming the failed step otherwise.
# Every wait has a timeout (AONAV_SELFTEST_TIMEOUT seconds for a job array, 300 unless set).
set -euo pipefail

SCENES=4
EPISODES_PER_SCENE=5
CANCELLED_TASK=2
JOB_TIMEOUT="${AONAV_SELFTEST_TIMEOUT:-300}"
PY=/usr/bin/python3

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
AONAV="${AONAV:-$ROOT/build/bin/aonav}"
# The job script under test (another copy of it with AONAV_SLURM_RUN=FILE); submitted from $ROOT.
SLURM_RUN="${AONAV_SLURM_RUN:-scripts/slurm_run.sh}"
STARTED=$SECONDS

say() { printf '[slurm_selftest %3ds] %s\n' "$((SECONDS - STARTED))" "$*" >&2; }
die() {
  printf '[slurm_selftest %3ds] FAILED: %s\n' "$((SECONDS - STARTED))" "$*" >&2
  exit 1
}

# --- preconditions --------------------------------------------------------------------------------
[[ "$(id -u)" == 0 ]] || die "run as root (it installs packages and starts munged, slurmctld and slurmd)"
# shellcheck source=/dev/null
[[ -r /etc/os-release ]] && . /etc/os-release
[[ "${ID:-}" == debian ]] || die "made for Debian 12 (this is ${PRETTY_NAME:-an unknown system}: no /etc/os-release naming debian)"
[[ "${VERSION_ID:-}" == 12 ]] || say "warning: made for Debian 12, this is ${PRETTY_NAME}; going on"
[[ -x "$AONAV" ]] || die "no aonav binary at $AONAV (build it first, or set AONAV=/path/to/aonav)"
[[ -r "$ROOT/$SLURM_RUN" || -r "$SLURM_RUN" ]] || die "no job script $SLURM_RUN"
[[ -x "$PY" ]] || die "no $PY (the independent check of the merged rows is written in python)"

# --- 1. packages ----------------------------------------------------------------------------------
missing=()
for tool in sbatch squeue scancel scontrol sinfo slurmctld slurmd munged; do
  command -v "$tool" >/dev/null 2>&1 || missing+=("$tool")
done
if ((${#missing[@]})); then
  say "installing slurm-wlm and munge (missing: ${missing[*]})"
  apt-get update -qq >&2 || die "apt-get update"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >&2 \
    || die "apt-get install slurm-wlm munge"
  for tool in "${missing[@]}"; do
    command -v "$tool" >/dev/null 2>&1 || die "$tool still missing after installing slurm-wlm and munge"
  done
else
  say "slurm-wlm and munge already installed"
fi

# --- 2. a private single-node cluster -------------------------------------------------------------
WORK="$(mktemp -d /tmp/aonav-slurm-selftest.XXXXXX)"
chmod 755 "$WORK"
DAEMON_PIDS=()
JOBS=()
OK=0
cleanup() {
  local rc=$?
  set +e
  if ((${#JOBS[@]})) && [[ -n "${SLURM_CONF:-}" ]]; then
    scancel "${JOBS[@]}" 2>/dev/null
    local t=0
    while ((t < 30)) && [[ -n "$(squeue -h -j "$(IFS=,; echo "${JOBS[*]}")" -o %i 2>/dev/null)" ]]; do
      sleep 1
      ((t++))
    done
  fi
  # Newest first: slurmd, slurmctld, munged.
  local i
  for ((i = ${#DAEMON_PIDS[@]} - 1; i >= 0; i--)); do
    local pid="${DAEMON_PIDS[i]}"
    kill -TERM "$pid" 2>/dev/null || continue
    local t=0
    while ((t < 20)) && kill -0 "$pid" 2>/dev/null; do
      sleep 0.5
      ((t++))
    done
    kill -KILL "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
  done
  if ((${#DAEMON_PIDS[@]})); then say "stopped the daemons it started (pids ${DAEMON_PIDS[*]})"; fi
  if [[ "$OK" == 1 && "${AONAV_SELFTEST_KEEP:-0}" != 1 ]]; then
    rm -rf "$WORK"
  else
    say "kept $WORK (daemon logs in $WORK/log, job output in $WORK/jobs)"
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'say "interrupted: cancelling its jobs and stopping its daemons"; exit 130' INT TERM
mkdir -p "$WORK"/{munge,state,spool,log,jobs,run}
say "working folder $WORK"

# Polls `$@` every half second until it succeeds; dies after $1 seconds naming $2.
wait_for() {
  local timeout="$1" what="$2"
  shift 2
  local deadline=$((SECONDS + timeout))
  until "$@"; do
    ((SECONDS < deadline)) || die "timed out after ${timeout}s waiting for $what"
    sleep 0.5
  done
}

# munged with its own key, socket, pid, seed and log files (never /etc/munge or the system socket).
MUNGE_SOCKET="$WORK/munge/munge.socket"
if command -v mungekey >/dev/null 2>&1; then
  mungekey --create --keyfile="$WORK/munge/munge.key" >&2 || die "mungekey --create"
else
  dd if=/dev/urandom of="$WORK/munge/munge.key" bs=1024 count=1 status=none || die "writing a munge key"
fi
chmod 700 "$WORK/munge"
chmod 400 "$WORK/munge/munge.key"
munged --foreground --force --key-file="$WORK/munge/munge.key" --socket="$MUNGE_SOCKET" \
  --pid-file="$WORK/run/munged.pid" --seed-file="$WORK/munge/munge.seed" \
  --log-file="$WORK/log/munged.log" >>"$WORK/log/munged.out" 2>&1 &
DAEMON_PIDS+=($!)
munge_up() { munge --socket="$MUNGE_SOCKET" -n 2>/dev/null | unmunge --socket="$MUNGE_SOCKET" >/dev/null 2>&1; }
wait_for 20 "munged to answer on $MUNGE_SOCKET (log: $WORK/log/munged.log)" munge_up
say "munged up (pid ${DAEMON_PIDS[-1]})"

# The node as slurmd sees it; two free loopback ports for slurmctld and slurmd.
HW="$(slurmd -C | head -1)"
field() { sed -n "s/.*\\b$1=\\([0-9]*\\).*/\\1/p" <<<"$HW"; }
CPUS="$(field CPUs)"
MEMORY_MB="$(field RealMemory)"
[[ -n "$CPUS" && -n "$MEMORY_MB" ]] || die "cannot read CPUs and RealMemory from 'slurmd -C': $HW"
read -r CTLD_PORT SLURMD_PORT < <("$PY" -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')
HOST="$(hostname -s)"
NODE=aonavselftest
export SLURM_CONF="$WORK/slurm.conf"
cat >"$SLURM_CONF" <<EOF
# Written by aonav's scripts/slurm_selftest.sh for one run; removed with its folder.
ClusterName=aonavselftest
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$MUNGE_SOCKET
CredType=cred/munge
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/run/slurmctld.pid
SlurmdPidFile=$WORK/run/slurmd.pid
SlurmctldLogFile=$WORK/log/slurmctld.log
SlurmdLogFile=$WORK/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
KillWait=5
MinJobAge=3600
NodeName=$NODE NodeAddr=127.0.0.1 NodeHostname=$HOST CPUs=$CPUS RealMemory=$MEMORY_MB State=UNKNOWN
PartitionName=selftest Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
say "slurm.conf for node $NODE: CPUs=$CPUS RealMemory=${MEMORY_MB}MB, slurmctld on 127.0.0.1:$CTLD_PORT, slurmd on :$SLURMD_PORT"

slurmctld -D -i -f "$SLURM_CONF" >>"$WORK/log/slurmctld.out" 2>&1 &
DAEMON_PIDS+=($!)
ctld_up() { scontrol ping 2>/dev/null | grep -q 'is UP'; }
wait_for 30 "slurmctld to answer (log: $WORK/log/slurmctld.log)" ctld_up
slurmd -D -N "$NODE" -f "$SLURM_CONF" >>"$WORK/log/slurmd.out" 2>&1 &
DAEMON_PIDS+=($!)
node_idle() { [[ "$(sinfo -h -n "$NODE" -o %T 2>/dev/null)" == idle ]]; }
wait_for 60 "node $NODE to be idle (logs: $WORK/log/slurmd.log, slurmctld.log)" node_idle
say "slurmctld (pid ${DAEMON_PIDS[1]}) and slurmd (pid ${DAEMON_PIDS[2]}) up, node $NODE idle"

# --- 3. a multi-scene split made with aonav's CLI -------------------------------------------------
# aonav episodes writes one scene's split; the scenes' files are joined into one R2R-CE split (ids
# renumbered 1..N, the vocabulary rebuilt as the union and every instruction's tokens mapped to it,
# scene_load joined), then read back with aonav episodes --info.
SPLIT="$WORK/split"
mkdir -p "$SPLIT"
for k in $(seq 1 "$SCENES"); do
  "$AONAV" episodes --scene "builtin:$k" --n "$EPISODES_PER_SCENE" --seed "$k" --out "$SPLIT/scene_$k.json.gz" \
    >"$SPLIT/scene_$k.answer.json" 2>"$SPLIT/scene_$k.err" \
    || die "aonav episodes --scene builtin:$k: $(cat "$SPLIT/scene_$k.err")"
done
EPISODES="$SPLIT/val_selftest.json.gz"
"$PY" - "$EPISODES" "$SPLIT"/scene_?.json.gz <<'EOF' || die "joining the scenes' episode files"
import gzip, json, sys
out, parts = sys.argv[1], sys.argv[2:]
episodes, gt, scene_load, words = [], {}, {}, set()
loaded = []
for part in parts:
    with gzip.open(part, "rt") as f:
        split = json.load(f)
    with gzip.open(part.replace(".json.gz", "_gt.json.gz"), "rt") as f:
        loaded.append((split, json.load(f)))
    itos = split["instruction_vocab"]["itos"]
    words.update(w for w in itos if w not in ("<pad>", "<unk>", "<s>", "</s>"))
    scene_load.update(split["scene_load"])
itos = ["<pad>", "<unk>", "<s>", "</s>"] + sorted(words)
stoi = {w: i for i, w in enumerate(itos)}
for split, split_gt in loaded:
    old = split["instruction_vocab"]["itos"]
    for e in split["episodes"]:
        new_id = len(episodes) + 1
        gt[str(new_id)] = split_gt[str(e["episode_id"])]
        e["episode_id"] = new_id
        e["trajectory_id"] = new_id
        e["instruction"]["instruction_tokens"] = [stoi[old[t]] for t in e["instruction"]["instruction_tokens"]]
        episodes.append(e)
vocab = {"PAD_INDEX": 0, "UNK_INDEX": 1, "itos": itos, "num_vocab": len(itos), "stoi": stoi,
         "word2idx_dict": stoi, "word_list": itos}
with gzip.open(out, "wt") as f:
    json.dump({"episodes": episodes, "instruction_vocab": vocab, "scene_load": scene_load}, f)
with gzip.open(out.replace(".json.gz", "_gt.json.gz"), "wt") as f:
    json.dump(gt, f)
EOF
"$AONAV" episodes --info "$EPISODES" >"$SPLIT/info.json" 2>"$SPLIT/info.err" \
  || die "aonav episodes --info $EPISODES refuses the joined split: $(cat "$SPLIT/info.err")"
read -r EPISODE_COUNT SCENE_COUNT < <("$PY" -c '
import gzip, json, sys
e = json.load(gzip.open(sys.argv[1], "rt"))["episodes"]
print(len(e), len({x["scene_id"] for x in e}))' "$EPISODES")
((EPISODE_COUNT == SCENES * EPISODES_PER_SCENE && SCENE_COUNT == SCENES)) \
  || die "the split holds $EPISODE_COUNT episodes of $SCENE_COUNT scenes, expected $((SCENES * EPISODES_PER_SCENE)) of $SCENES"
say "split $EPISODES: $EPISODE_COUNT episodes over $SCENE_COUNT scenes (builtin:1..$SCENES)"

# --- 4. the job array, a cancelled task, its resubmission, the merge ------------------------------
OUT="$WORK/run"
RUN_OPTIONS=()  # the defaults: offline heuristic low level, oracle PathAgent, safety.mode as shipped
SBATCH_OPTIONS=(--parsable --output="$WORK/jobs/%A_%a.out" --error="$WORK/jobs/%A_%a.err")
# slurm_run.sh asks for 2 CPUs and 8 GB; on a smaller node ask for what there is.
((CPUS >= 2)) || SBATCH_OPTIONS+=(--cpus-per-task="$CPUS")
((MEMORY_MB >= 8192)) || SBATCH_OPTIONS+=(--mem="$((MEMORY_MB / 2))M")
TASKS=$((SCENES))
LAST=$((TASKS - 1))

# "ID_TASK STATE" per array task of job $1, pending tasks listed one by one.
task_states() { squeue -h -r -j "$1" -o '%i %T' 2>/dev/null || true; }
job_gone() { [[ -z "$(task_states "$1")" ]]; }
rows_of() { if [[ -f "$1/results.jsonl" ]]; then wc -l <"$1/results.jsonl"; else echo 0; fi; }
# JobState and ExitCode of one finished (array task) job from slurmctld's records (MinJobAge keeps them).
final_state() {
  scontrol show job "$1" 2>/dev/null | tr ' ' '\n' | sed -n 's/^\(JobState\|ExitCode\)=//p' | paste -sd' '
}

cd "$ROOT"  # slurm_run.sh finds build/bin/aonav from the submit folder
JOB="$(sbatch "${SBATCH_OPTIONS[@]}" --array=0-"$LAST" "$SLURM_RUN" "$EPISODES" "$OUT" \
  ${RUN_OPTIONS[@]+"${RUN_OPTIONS[@]}"})" || die "sbatch --array=0-$LAST $SLURM_RUN"
JOB="${JOB%%;*}"
JOBS+=("$JOB")
say "submitted job array $JOB (tasks 0-$LAST): sbatch --array=0-$LAST $SLURM_RUN $EPISODES $OUT"

# Cancel task $CANCELLED_TASK while it runs, once it has written its first row (so the resubmission
# must resume it), long before its last one.
victim="${JOB}_${CANCELLED_TASK}"
victim_ready() {
  local state
  state="$(task_states "$JOB" | awk -v id="$victim" '$1 == id { print $2 }')"
  if [[ -z "$state" ]]; then
    die "task $victim left the queue before it could be cancelled ($(final_state "$victim")); rows: $(rows_of "$OUT/shard_$CANCELLED_TASK")"
  fi
  [[ "$state" == RUNNING ]] && (($(rows_of "$OUT/shard_$CANCELLED_TASK") >= 1))
}
wait_for "$JOB_TIMEOUT" "task $victim to run and write its first row" victim_ready
scancel "$victim" || die "scancel $victim"
rows_at_cancel="$(rows_of "$OUT/shard_$CANCELLED_TASK")"
say "cancelled $victim while RUNNING, after $rows_at_cancel row(s) of shard $CANCELLED_TASK"
victim_gone() { ! task_states "$JOB" | awk '{ print $1 }' | grep -qx "$victim"; }
wait_for 60 "cancelled task $victim to leave the queue" victim_gone
victim_final="$(final_state "$victim")"
[[ "$victim_final" == CANCELLED* ]] || die "task $victim ended as '$victim_final', not CANCELLED"
rows_after_cancel="$(rows_of "$OUT/shard_$CANCELLED_TASK")"
((rows_after_cancel < EPISODES_PER_SCENE)) \
  || die "shard $CANCELLED_TASK has all $rows_after_cancel rows although its task was cancelled: nothing left to resume"
say "$victim is $victim_final with $rows_after_cancel of its $EPISODES_PER_SCENE rows written"

wait_for "$JOB_TIMEOUT" "job array $JOB to finish" job_gone "$JOB"
for task in $(seq 0 "$LAST"); do
  ((task == CANCELLED_TASK)) && continue
  state="$(final_state "${JOB}_$task")"
  [[ "$state" == "COMPLETED 0:0" ]] \
    || die "task ${JOB}_$task ended '$state' (output: $WORK/jobs/${JOB}_$task.err)"
done
say "tasks other than $CANCELLED_TASK completed (exit 0); resubmitting task $CANCELLED_TASK"

RESUB="$(sbatch "${SBATCH_OPTIONS[@]}" --array="$CANCELLED_TASK" "$SLURM_RUN" "$EPISODES" "$OUT" \
  ${RUN_OPTIONS[@]+"${RUN_OPTIONS[@]}"})" || die "sbatch --array=$CANCELLED_TASK $SLURM_RUN"
RESUB="${RESUB%%;*}"
JOBS+=("$RESUB")
say "resubmitted: job $RESUB, sbatch --array=$CANCELLED_TASK $SLURM_RUN $EPISODES $OUT"
wait_for "$JOB_TIMEOUT" "resubmitted job $RESUB to finish" job_gone "$RESUB"
state="$(final_state "${RESUB}_$CANCELLED_TASK")"
if [[ "$state" != "COMPLETED 0:0" ]]; then
  err="$(tail -3 "$WORK/jobs/${RESUB}_$CANCELLED_TASK.err" 2>/dev/null)"
  hint=""
  if grep -q -- "--shard = $CANCELLED_TASK/1" <<<"$err"; then
    hint=" (the job script took the shard count from SLURM_ARRAY_TASK_COUNT, which is 1 for a task resubmitted alone, not the first submission's $TASKS)"
  fi
  die "resubmitted task ${RESUB}_$CANCELLED_TASK ended '$state': $err$hint"
fi
say "resubmitted task ${RESUB}_$CANCELLED_TASK completed; shard $CANCELLED_TASK has $(rows_of "$OUT/shard_$CANCELLED_TASK") rows"
# What the resumed run said it would do (evidence only; the check below counts the rows itself).
resumed="$(grep -m1 'episode(s) to run' "$WORK/jobs/${RESUB}_$CANCELLED_TASK.err" 2>/dev/null || true)"
say "the resubmitted task said: ${resumed:-(no 'episode(s) to run' line on its stderr)}"

"$AONAV" merge "$OUT"/shard_* --out "$OUT/merged" >"$WORK/merge.json" 2>"$WORK/merge.err" \
  || die "aonav merge: $(cat "$WORK/merge.err")"
say "aonav merge $OUT/shard_* --out $OUT/merged done"

# --- the check, independent of aonav: plain JSON reading in python --------------------------------
"$PY" - "$EPISODES" "$OUT" "$TASKS" "$CANCELLED_TASK" "$rows_after_cancel" <<'EOF' || die "the merged rows do not match the split (above)"
import collections, gzip, json, os, sys
episodes_file, out, tasks, cancelled, rows_after_cancel = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4], int(sys.argv[5])
split = {str(e["episode_id"]): e["scene_id"] for e in json.load(gzip.open(episodes_file, "rt"))["episodes"]}
problems = []

def rows(folder):
    with open(os.path.join(folder, "results.jsonl")) as f:
        return [json.loads(line) for line in f if line.strip()]

def exactly_once(name, got):
    count = collections.Counter(str(r["episode_id"]) for r in got)
    twice = sorted(i for i, n in count.items() if n > 1)
    missing = sorted(set(split) - set(count), key=int)
    extra = sorted(set(count) - set(split))
    if twice: problems.append(f"{name}: episodes with more than one row: {twice}")
    if missing: problems.append(f"{name}: episodes without a row: {missing}")
    if extra: problems.append(f"{name}: rows of episodes not in the split: {extra}")
    for r in got:
        i = str(r["episode_id"])
        if i in split and r.get("scene_id") != split[i]:
            problems.append(f"{name}: episode {i} ran on {r.get('scene_id')}, the split says {split[i]}")

merged = rows(os.path.join(out, "merged"))
exactly_once("merged/results.jsonl", merged)
arms = {r.get("arm") for r in merged}
if len(arms) != 1: problems.append(f"merged rows of several arms: {sorted(map(str, arms))}")
errors = [str(r["episode_id"]) for r in merged if r.get("status") == "error"]
if errors: problems.append(f"rows with status error: {errors}")
# The shards on their own: together every episode once (the resumed shard counts none twice), and
# each scene in one shard only (slurm_run.sh's --shard i/N gives whole scenes with N scenes or more).
shards = [rows(os.path.join(out, f"shard_{t}")) for t in range(tasks)]
exactly_once("shard_*/results.jsonl together", [r for s in shards for r in s])
scene_shards = collections.defaultdict(set)
for t, s in enumerate(shards):
    for r in s: scene_shards[r.get("scene_id")].add(t)
split_scenes = sorted(set(split.values()))
for scene, held in sorted(scene_shards.items()):
    if len(held) != 1: problems.append(f"scene {scene} is in shards {sorted(held)}")
with open(os.path.join(out, "merged", "predictions.json")) as f:
    predicted = set(json.load(f))
if predicted != set(split):
    problems.append(f"merged/predictions.json: {len(predicted)} episodes, not the split's {len(split)}")
for p in problems: print("slurm_selftest check:", p, file=sys.stderr)
if problems: sys.exit(1)
per_shard = ", ".join(f"shard_{t} {len(s)}" for t, s in enumerate(shards))
print(f"slurm_selftest check: {len(merged)} merged rows = the split's {len(split)} episodes, each once "
      f"({len(split_scenes)} scenes, arm {arms.pop()}); {per_shard}; shard_{cancelled} had "
      f"{rows_after_cancel} when cancelled", file=sys.stderr)
EOF

OK=1
say "PASSED in $((SECONDS - STARTED))s: job array $JOB with task ${JOB}_$CANCELLED_TASK cancelled and resubmitted as $RESUB; every one of the $EPISODE_COUNT episodes merged exactly once"
