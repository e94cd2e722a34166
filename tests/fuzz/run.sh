#!/usr/bin/env bash
# Runs aonav's libFuzzer targets, each for a bounded time, and fails when any of them finds
# something (a crash, an uncaught exception, a sanitizer report, a leak, a timeout, out-of-memory).
#   bash tests/fuzz/run.sh BUILD_DIR [SECONDS_PER_TARGET (default 20)] [TARGET ...]
# BUILD_DIR is a clang build with -DAONAV_SANITIZE=ON -DAONAV_BUILD_FUZZERS=ON (see
# tests/fuzz/CMakeLists.txt). Seeds: tests/fuzz/corpus/<name>/, plus, generated here, the
# repository's config/default.yaml, config/trees/*.xml and every tests/regression/cases/* case;
# token dictionaries: tests/fuzz/dict/. AONAV_FUZZ_JOBS targets run at once (default: one per core).
# New inputs are kept in BUILD_DIR/fuzz-corpus/<target>/ (so a local rerun goes on from there),
# logs in BUILD_DIR/fuzz-logs/, reproducers in BUILD_DIR/fuzz-artifacts/.
set -euo pipefail
if [ $# -lt 1 ]; then
  sed -n '2,10p' "$0" >&2
  exit 2
fi
src="$(cd "$(dirname "$0")/../.." && pwd)"
build="$(cd "$1" && pwd)"
seconds="${2:-20}"
shift $(($# < 2 ? $# : 2))
targets=("$@")
if [ "${#targets[@]}" -eq 0 ]; then
  targets=(aonav_answer_parser_fuzz aonav_path_json_fuzz aonav_config_yaml_fuzz aonav_bt_xml_fuzz
           aonav_regression_case_fuzz aonav_map_file_fuzz aonav_mesh_fuzz aonav_episode_file_fuzz)
fi

: "${ASAN_OPTIONS:=detect_leaks=1:check_initialization_order=1:strict_init_order=1}"
: "${UBSAN_OPTIONS:=print_stacktrace=1:halt_on_error=1}"
: "${LSAN_OPTIONS:=suppressions=$src/tests/sanitizers/lsan.supp:print_suppressions=0}"
export ASAN_OPTIONS UBSAN_OPTIONS LSAN_OPTIONS

# Seeds generated from files the repository already holds.
seeds="$build/fuzz-seeds"
rm -rf "$seeds"
mkdir -p "$seeds/aonav_config_yaml_fuzz" "$seeds/aonav_bt_xml_fuzz" "$seeds/aonav_regression_case_fuzz"
cp "$src/config/default.yaml" "$seeds/aonav_config_yaml_fuzz/default.yaml"
cp "$src"/config/trees/*.xml "$seeds/aonav_bt_xml_fuzz/"
for case_dir in "$src"/tests/regression/cases/*/; do
  name="$(basename "$case_dir")"
  # case.yaml, proposals.json and expect.yaml joined by the separator regression_case_fuzz.cpp splits at.
  {
    cat "$case_dir/case.yaml"
    printf '\n----8<----\n'
    cat "$case_dir/proposals.json"
    if [ -f "$case_dir/expect.yaml" ]; then
      printf '\n----8<----\n'
      cat "$case_dir/expect.yaml"
    fi
  } > "$seeds/aonav_regression_case_fuzz/$name.txt"
  # A case's `config:` section is also a config file.
  if grep -q '^config:' "$case_dir/case.yaml"; then
    sed -n '/^config:/,/^[a-z_]*:/p' "$case_dir/case.yaml" | sed -e '1d' -e '/^[a-z_]*:/d' -e 's/^  //' \
      > "$seeds/aonav_config_yaml_fuzz/$name.yaml"
  fi
done

# One job per target, AONAV_FUZZ_JOBS at a time (default: one per core); each job's report goes to
# a file, printed in target order at the end.
fuzz_one() {
  local target="$1" report="$2"
  local binary="$build/bin/$target" name="${target#aonav_}"
  name="${name%_fuzz}"
  local corpus="$build/fuzz-corpus/$target" artifacts="$build/fuzz-artifacts/$target"
  local log="$build/fuzz-logs/$target.log"
  mkdir -p "$corpus" "$artifacts" "$build/fuzz-logs"
  rm -f "$artifacts"/*
  local dirs=("$corpus")
  [ -d "$src/tests/fuzz/corpus/$name" ] && dirs+=("$src/tests/fuzz/corpus/$name")
  [ -d "$seeds/$target" ] && dirs+=("$seeds/$target")
  local dict
  case "$name" in
    answer_parser | path_json | episode_file) dict=json ;;
    bt_xml) dict=xml ;;
    map_file) dict=octomap ;;
    mesh) dict=mesh ;;
    *) dict=yaml ;;
  esac
  local start=$SECONDS
  # -timeout: an input taking longer is a hang; -rss_limit_mb: more memory is a finding too.
  if "$binary" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
       -dict="$src/tests/fuzz/dict/$dict.dict" -artifact_prefix="$artifacts/" "${dirs[@]}" > "$log" 2>&1; then
    local runs cov
    runs="$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || true)"
    cov="$(grep -Eo 'cov: [0-9]+' "$log" | tail -1 || true)"
    echo "fuzz: $target ok ($((SECONDS - start)) s, ${runs:-?} inputs, ${cov:-cov: ?}," \
         "$(find "$corpus" -type f | wc -l) inputs kept in $corpus)" > "$report"
    return 0
  fi
  {
    echo "fuzz: $target FAILED after $((SECONDS - start)) s; the end of $log:"
    grep -v -E '^#[0-9]+|NEW_FUNC' "$log" | tail -60
    local artifact
    for artifact in "$artifacts"/*; do
      [ -f "$artifact" ] || continue
      echo "fuzz: reproducer $artifact (replay: $binary $artifact), base64:"
      base64 -w0 "$artifact"
      echo
    done
  } > "$report"
  return 1
}

for target in "${targets[@]}"; do
  if [ ! -x "$build/bin/$target" ]; then
    echo "fuzz: $build/bin/$target not built (cmake --build $build --target aonav_fuzzers)" >&2
    exit 2
  fi
done
jobs_max="${AONAV_FUZZ_JOBS:-$(nproc)}"
reports="$build/fuzz-reports"
rm -rf "$reports"
mkdir -p "$reports"
echo "fuzz: ${#targets[@]} targets, ${seconds} s each, $jobs_max at a time"
running=0
for target in "${targets[@]}"; do
  if [ "$running" -ge "$jobs_max" ]; then
    wait -n || true  # a failure shows in its report
    running=$((running - 1))
  fi
  fuzz_one "$target" "$reports/$target" &
  running=$((running + 1))
done
wait
status=0
for target in "${targets[@]}"; do
  cat "$reports/$target"
  grep -q "^fuzz: $target ok" "$reports/$target" || status=1
done
exit "$status"
