#!/usr/bin/env bash
# Installs dependencies, builds aonav with warnings as errors, and runs every test (ctest). Then the
# sanitizer stage: a clang build with AddressSanitizer + UndefinedBehaviorSanitizer (AONAV_SANITIZE)
# runs the planning, perception and executive suites and every libFuzzer target (tests/fuzz/run.sh)
# for AONAV_FUZZ_SECONDS each; any sanitizer report, crash or fuzzer finding fails the script.
# AONAV_SANITIZERS=0 skips that stage (local use; CI runs it).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
BUILD_DIR="${AONAV_BUILD_DIR:-build}"
stage_start=$SECONDS
# AONAV_BUILD_PYTHON=ON: a missing pybind11 or numpy fails here instead of skipping the Python
# module; its pytest suite is the ctest test aonav_python_tests.
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DAONAV_WARNINGS_AS_ERRORS=ON \
  -DAONAV_BUILD_BENCHMARKS=ON -DAONAV_BUILD_PYTHON=ON
cmake --build "$BUILD_DIR" -j"$(nproc)"
ctest --test-dir "$BUILD_DIR" --output-on-failure -j"$(nproc)"
echo "test.sh: build and tests took $((SECONDS - stage_start)) s"

if [ "${AONAV_SANITIZERS:-1}" = "0" ]; then exit 0; fi

# --- Sanitizer stage -------------------------------------------------------------------------
# One clang build serves the sanitized test suites and the fuzzers. -O1 with line tables: readable
# stacks at a bearable slowdown; assertions stay on.
SAN_DIR="${AONAV_SANITIZE_BUILD_DIR:-build-asan}"
FUZZ_SECONDS="${AONAV_FUZZ_SECONDS:-30}"
stage_start=$SECONDS
cmake -S . -B "$SAN_DIR" -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" -DAONAV_SANITIZE=ON -DAONAV_BUILD_FUZZERS=ON
cmake --build "$SAN_DIR" -j"$(nproc)" --target aonav_planning_tests aonav_perception_tests \
  aonav_executive_tests aonav_fuzzers
echo "test.sh: sanitizer build took $((SECONDS - stage_start)) s"

# A report ends the process with exit code 86 (a failed test gives 1). Exclusions name third-party
# code only: tests/sanitizers/lsan.supp (run time), ubsan_ignorelist.txt (compile time).
export ASAN_OPTIONS="detect_leaks=1:check_initialization_order=1:strict_init_order=1:exitcode=86"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:exitcode=86"
export LSAN_OPTIONS="exitcode=86:suppressions=$PWD/tests/sanitizers/lsan.supp:print_suppressions=0"
sanitizer_report='ERROR: (Address|Leak)Sanitizer|runtime error:|SUMMARY: (Address|Leak|UndefinedBehavior)Sanitizer'

# These pass or fail with wall time, which ASan's slowdown and the other job on the core change.
# The first two pass on a success rate of repairs over randomly drawn cases, and clang draws other
# cases than gcc (Vector3d(x(rng), y(rng), 0) leaves the order of the draws to the compiler).
# Measured at 415ae70: the first (repair.time_budget 0.2 s, no iteration bound) solves 96 of 100
# (99 needed; 98 at 26b54ab) under ASan and passes with clang alone; the Freiburg one (real data,
# skipped without it) repairs 16 of 40 (20 needed) with clang even without sanitizers; gcc passes
# both. The third (8 concurrent repairs must give the same detour) passed 3 of 3 alone under ASan
# at 6b37f29 and failed beside another sanitized job: the 0.25 s time cap ends planning before the
# 1000 iterations. So here a sanitizer report or crash in them fails the stage, a failed assertion
# does not; the first stage (gcc) holds them to it.
WALL_TIME_TESTS="OmplPathRepairer.SolvesWherePathsExistAndEveryRepairPassesTheOracle"
WALL_TIME_TESTS+=":OmplPathRepairer.RepairsOnTheFreiburgMapPassTheOracle"
WALL_TIME_TESTS+=":OmplPathRepairer.TheShippedBoundGivesTheSameDetourUnderConcurrentLoad"

# Runs one shard of one suite (from its ctest working directory) and classifies the outcome.
run_sanitized() {
  local suite="$1" shard="$2" shards="$3" filter="$4" strict="$5"
  local log="$SAN_LOGS/${suite}-${strict}-${shard}.log" rc=0
  (cd "$SAN_DIR/tests" && GTEST_TOTAL_SHARDS="$shards" GTEST_SHARD_INDEX="$shard" \
     timeout 1800 "../bin/aonav_${suite}_tests" --gtest_brief=1 --gtest_filter="$filter") > "$log" 2>&1 || rc=$?
  if grep -Eq "$sanitizer_report" "$log" || { [ "$rc" -ne 0 ] && [ "$rc" -ne 1 ]; } ||
     { [ "$rc" -eq 1 ] && [ "$strict" = strict ]; }; then
    echo "test.sh: sanitized $suite tests (shard $shard/$shards, $strict) FAILED with exit code $rc:"
    cat "$log"
    return 1
  fi
  if [ "$rc" -eq 1 ]; then
    echo "test.sh: sanitized $suite wall-time tests failed an assertion (not fatal here):"
    grep -E '^\[  FAILED|Failure|Expected|actual|solved|detours' "$log" || true
  fi
  echo "test.sh: sanitized $suite tests (shard $shard/$shards, $strict) passed"
}

stage_start=$SECONDS
SAN_DIR="$(cd "$SAN_DIR" && pwd)"
SAN_LOGS="$SAN_DIR/sanitizer-logs"
rm -rf "$SAN_LOGS"
mkdir -p "$SAN_LOGS"
# Longest first, one job per core.
jobs_spec=(
  "planning 0 1 $WALL_TIME_TESTS lenient"
  "executive 0 2 * strict"
  "executive 1 2 * strict"
  "planning 0 2 -$WALL_TIME_TESTS strict"
  "planning 1 2 -$WALL_TIME_TESTS strict"
  "perception 0 1 * strict"
)
san_status=0
running=0
for spec in "${jobs_spec[@]}"; do
  if [ "$running" -ge "$(nproc)" ]; then
    wait -n || san_status=1
    running=$((running - 1))
  fi
  # shellcheck disable=SC2086  # the spec is split into the function's arguments on purpose
  set -f
  run_sanitized $spec &
  set +f
  running=$((running + 1))
done
while [ "$running" -gt 0 ]; do
  wait -n || san_status=1
  running=$((running - 1))
done
echo "test.sh: sanitized tests took $((SECONDS - stage_start)) s"

stage_start=$SECONDS
fuzz_status=0
bash tests/fuzz/run.sh "$SAN_DIR" "$FUZZ_SECONDS" || fuzz_status=1
echo "test.sh: fuzzing took $((SECONDS - stage_start)) s"
if [ "$san_status" -ne 0 ] || [ "$fuzz_status" -ne 0 ]; then
  echo "test.sh: sanitizer stage FAILED (tests: $san_status, fuzzers: $fuzz_status)" >&2
  exit 1
fi
