#!/usr/bin/env bash
# No tracked text file names a path of one machine (issue 26): a README command, a comment or a test
# that names a folder under /work, /root or /home works only where that folder exists. Write a path
# relative to the checkout (../shared/data/...) or a placeholder (DATA/...) instead.
# Usage: machine_paths_test.sh SOURCE_DIR. Exit 77 (skipped) outside a git checkout.
set -u
SRC="$1"
if ! git -C "$SRC" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  echo "skipped: $SRC is not a git checkout (nothing lists its tracked files)"
  exit 77
fi
# An absolute path starting a word: at the line's start or after a blank, quote, backtick, '=', '(',
# ',' or ':' (so https://host/work/x and a/work/b are left alone).
PATTERN='(^|[[:space:]"'"'"'`=(,:])/(work|root|home)/'

fail=0
# Positive and negative controls: the pattern must catch each machine path and pass each
# relative or URL path, else an empty finding below proves nothing.
# (Each sample's leading slash is $R, so this file holds no machine path itself.)
R=/
for sample in "${R}work/shared/data/x.bt" "see \`${R}root/.cache/y\`" "--scene=${R}home/me/a.glb" \
              "\"${R}work/main/build\"" "x (${R}work/shared/REFERENCE.md)"; do
  if ! printf '%s\n' "$sample" | grep -Eq "$PATTERN"; then
    echo "FAIL: the pattern misses the machine path in: $sample"; fail=1
  fi
done
for sample in '../shared/data/x.bt' 'DATA/omplapp/Home_env.dae' 'https://github.com/a/work/b' \
              'build/work/x' 'ros2/home/y'; do
  if printf '%s\n' "$sample" | grep -Eq "$PATTERN"; then
    echo "FAIL: the pattern flags a path that is not a machine path: $sample"; fail=1
  fi
done

# Every tracked file that is not binary (grep -I), with file:line of each finding.
found="$(cd "$SRC" && git ls-files -z | xargs -0 grep -InE "$PATTERN" -- 2>/dev/null)"
if [ -n "$found" ]; then
  echo "FAIL: tracked files name machine paths:"
  printf '%s\n' "$found"
  fail=1
else
  echo "ok: no tracked text file of $(cd "$SRC" && git ls-files | wc -l) names a machine path"
fi
exit "$fail"
