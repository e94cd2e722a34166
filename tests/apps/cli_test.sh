#!/usr/bin/env bash
# End-to-end checks of the aonav CLI: verdicts exit 0, bad input exits 2 with a message naming it.
set -u
AONAV="$1"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
fail=0
expect() {  # expect CODE DESCRIPTION -- command...
  local want="$1" what="$2"; shift 3
  "$@" >"$WORK/out" 2>"$WORK/err"
  local got=$?
  if [ "$got" -ne "$want" ]; then
    echo "FAIL: $what: exit $got, expected $want"; cat "$WORK/err"; fail=1
  else
    echo "ok: $what"
  fi
}
expect 0 "demo runs" -- "$AONAV" demo --out "$WORK/demo" --view-size 128
[ -s "$WORK/demo/topdown.png" ] || { echo "FAIL: demo wrote no picture"; fail=1; }
MAP="$WORK/demo/map.bt"
echo '{"points": [[1.0, 2.0, 0.0], [6.0, 2.3, 0.0]]}' >"$WORK/path.json"
expect 0 "check of a colliding path still exits 0" -- "$AONAV" check --map "$MAP" --path "$WORK/path.json"
grep -q '"collision_free"' "$WORK/out" || { echo "FAIL: check printed no verdict"; fail=1; }
expect 0 "repair" -- "$AONAV" repair --map "$MAP" --path "$WORK/path.json"
grep -q '"status"' "$WORK/out" || { echo "FAIL: repair printed no status"; fail=1; }
expect 0 "actions" -- "$AONAV" actions --path "$WORK/path.json" --pose "1 2 0 0" --stop
grep -q 'STOP' "$WORK/out" || { echo "FAIL: actions lack STOP"; fail=1; }
echo '{"points": [[1, 2]]}' >"$WORK/bad.json"
expect 2 "malformed path" -- "$AONAV" check --map "$MAP" --path "$WORK/bad.json"
grep -q 'points\[0\]' "$WORK/err" || { echo "FAIL: error does not name points[0]"; fail=1; }
expect 2 "missing map" -- "$AONAV" check --map "$WORK/none.bt" --path "$WORK/path.json"
grep -q 'none.bt' "$WORK/err" || { echo "FAIL: error does not name the map"; fail=1; }
expect 2 "bad radius" -- "$AONAV" check --map "$MAP" --path "$WORK/path.json" --radius -1
grep -q 'robot.radius' "$WORK/err" || { echo "FAIL: error does not name robot.radius"; fail=1; }
expect 2 "bad unknown policy" -- "$AONAV" check --map "$MAP" --path "$WORK/path.json" --unknown maybe
expect 2 "bad pose" -- "$AONAV" actions --path "$WORK/path.json" --pose "1 2"
expect 2 "unknown subcommand" -- "$AONAV" fly
expect 2 "missing frames folder" -- "$AONAV" map --frames "$WORK/nothing" --out "$WORK/m.bt"
[ -e "$WORK/m.bt" ] && { echo "FAIL: a map was written despite the error"; fail=1; }
exit $fail
