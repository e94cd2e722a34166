#!/usr/bin/env bash
# aonav pseudolabels (issue 16): resumable after kill -9 with nothing lost or repeated, shards that
# join to the whole, the ETPNav export's .npy shapes, --evaluate, the dry run's estimate and bad input.
set -u
AONAV="$1"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
fail=0
N=24
# Repairs end by repair.max_iterations, not by the wall-time cap, so an interrupted and resumed run
# (and each shard) labels exactly as an uninterrupted one at any machine load.
# 128 px: at 64 px the views leave too much floor unobserved for the support rule (the footprint's
# centre a radius from any unobserved floor) to prove any label.
BASE=(--scene builtin:1 --locations "$N" --set sim.view_size=128 --set repair.time_budget=10)
COMMON=("${BASE[@]}" --headings 2 --seed 3)
ok() { echo "ok: $1"; }
bad() { echo "FAIL: $1"; fail=1; }

"$AONAV" pseudolabels "${COMMON[@]}" --out "$WORK/full" >"$WORK/full.json" 2>"$WORK/full.err" \
  && ok "an uninterrupted run" || { bad "an uninterrupted run"; cat "$WORK/full.err"; }

# The same run, killed with SIGKILL once some records are on disk, then resumed.
"$AONAV" pseudolabels "${COMMON[@]}" --out "$WORK/killed" >/dev/null 2>"$WORK/killed.err" &
pid=$!
for _ in $(seq 1 600); do
  lines=$(cat "$WORK/killed/labels.jsonl" 2>/dev/null | wc -l)
  [ "$lines" -ge 5 ] && break
  sleep 0.1
done
kill -9 "$pid" 2>/dev/null
wait "$pid" 2>/dev/null
status=$?
[ "$status" -eq 137 ] && ok "the run was killed by SIGKILL (exit $status)" || bad "the run was not killed (exit $status)"
before=$(wc -l <"$WORK/killed/labels.jsonl")
[ "$before" -lt "$N" ] && ok "killed with $before of $N records written" || bad "the run finished before the kill"
# A torn last line, as a kill mid-write leaves it, must be cut away, not counted.
printf '{"location_id": "000023", "waypo' >>"$WORK/killed/labels.jsonl"
"$AONAV" pseudolabels "${COMMON[@]}" --out "$WORK/killed" >"$WORK/resumed.json" 2>"$WORK/resumed.err" \
  && ok "the resumed run" || { bad "the resumed run"; cat "$WORK/resumed.err"; }
grep -q "cut away a torn last line" "$WORK/resumed.err" && ok "the torn line is cut away" || bad "no torn line reported"
python3 - "$WORK/full/labels.jsonl" "$WORK/killed/labels.jsonl" "$N" "$before" <<'PY' && ok "nothing lost or repeated; every record equals the uninterrupted run's" || bad "records differ after resuming"
import json, sys
def load(path):
    rows = [json.loads(l) for l in open(path)]
    for r in rows:
        r.pop("seconds")
        r["cost"].pop("latency_s")
    return rows
full, resumed = load(sys.argv[1]), load(sys.argv[2])
n, before = int(sys.argv[3]), int(sys.argv[4])
ids = [r["location_id"] for r in resumed]
assert len(ids) == n and len(set(ids)) == n, (len(ids), len(set(ids)))
assert sorted(ids) == ["%06d" % i for i in range(n)]
by_id = {r["location_id"]: r for r in full}
for r in resumed:
    assert r == by_id[r["location_id"]], r["location_id"]
PY
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); sys.exit(not (d['records'] == $N and d['locations_not_labelled'] == 0 and d['labelled_now'] == $N - $before))" \
  "$WORK/resumed.json" && ok "the resumed run labelled only the missing locations" || bad "the resumed run's counts"

# Two shards label disjoint halves that join to the whole run.
"$AONAV" pseudolabels "${COMMON[@]}" --shard 0/2 --out "$WORK/s0" >/dev/null 2>&1 || bad "shard 0/2"
"$AONAV" pseudolabels "${COMMON[@]}" --shard 1/2 --out "$WORK/s1" >/dev/null 2>&1 || bad "shard 1/2"
python3 - "$WORK/full/labels.jsonl" "$WORK/s0/labels.jsonl" "$WORK/s1/labels.jsonl" <<'PY' && ok "shards 0/2 and 1/2 join to the whole, with the same records" || bad "shards do not join to the whole"
import json, sys
def load(path):
    rows = {}
    for l in open(path):
        r = json.loads(l)
        r.pop("seconds")
        r["cost"].pop("latency_s")
        rows[r["location_id"]] = r
    return rows
full, a, b = (load(p) for p in sys.argv[1:])
assert not set(a) & set(b) and sorted(list(a) + list(b)) == sorted(full), (len(a), len(b))
assert all(int(i) % 2 == 0 for i in a) and all(int(i) % 2 == 1 for i in b)
assert all(r == full[i] for part in (a, b) for i, r in part.items()), "a shard labelled a location differently"
PY

# The export: N x 120 x 12 float32 heatmaps (NumPy .npy version 1.0 headers), uint8 obstacles, the index.
python3 - "$WORK/full/export" "$N" <<'PY' && ok "export: .npy shapes and dtypes, index.json, reference.jsonl" || bad "export"
import ast, json, os, struct, sys
d, n = sys.argv[1], int(sys.argv[2])
def header(path):
    b = open(path, "rb").read()
    assert b[:8] == b"\x93NUMPY\x01\x00"
    size = struct.unpack("<H", b[8:10])[0]
    h = ast.literal_eval(b[10:10 + size].decode())
    return h, len(b) - 10 - size
for name, dtype, item in (("heatmaps_safe.npy", "<f4", 4), ("heatmaps_raw.npy", "<f4", 4), ("obstacle.npy", "|u1", 1)):
    h, data = header(os.path.join(d, name))
    assert h["descr"] == dtype and h["shape"] == (n, 120, 12) and not h["fortran_order"], (name, h)
    assert data == n * 120 * 12 * item, (name, data)
index = json.load(open(os.path.join(d, "index.json")))
assert index["angles"] == 120 and index["distances"] == 12 and len(index["locations"]) == n
assert [e["row"] for e in index["locations"]] == list(range(n))
assert sum(1 for _ in open(os.path.join(d, "reference.jsonl"))) == n
PY
expect_views() {
  "$AONAV" pseudolabels "${COMMON[@]}" --out "$WORK/full" --export-only --views 12 >"$WORK/views.json" 2>&1 || { bad "--export-only --views 12"; return; }
  python3 - "$WORK/full/export" <<'PY' && ok "--views 12: 12 RGB-D views per location" || bad "--views 12"
import ast, json, os, struct, sys
d = sys.argv[1]
e = json.load(open(os.path.join(d, "index.json")))["locations"][0]
for key, dtype, channels in (("rgb", "|u1", 3), ("depth", "<f4", 1)):
    b = open(os.path.join(d, e[key]), "rb").read()
    h = ast.literal_eval(b[10:10 + struct.unpack("<H", b[8:10])[0]].decode())
    assert h["descr"] == dtype and h["shape"] == (12, 128, 128, channels), h
PY
}
expect_views

# --evaluate against the navmesh reference: both label sets are reported side by side.
"$AONAV" pseudolabels --evaluate "$WORK/full" --reference "$WORK/full/export/reference.jsonl" >"$WORK/eval.json" 2>"$WORK/eval.err" \
  || { bad "--evaluate"; cat "$WORK/eval.err"; }
python3 - "$WORK/eval.json" "$N" <<'PY' && ok "--evaluate reports Chamfer, Hausdorff and reachability, raw vs safety-checked" || bad "--evaluate answer"
import json, sys
e, n = json.load(open(sys.argv[1])), int(sys.argv[2])
assert e["locations"] == n
for side in ("raw", "safety_checked"):
    s = e[side]
    assert s["waypoints"] > 0 and s["chamfer_m"] >= 0 and s["hausdorff_m"] >= s["chamfer_m"], side
    assert 0 <= s["reachable_collision_free"] <= 1
# Rejected labels are left out of the checked set, never added.
assert e["safety_checked"]["waypoints"] <= e["raw"]["waypoints"]
# The reference compared with itself: Chamfer and Hausdorff 0.
PY
"$AONAV" pseudolabels --evaluate "$WORK/full/export/reference.jsonl" --reference "$WORK/full/export/reference.jsonl" >"$WORK/self.json" 2>/dev/null
python3 -c "import json,sys; e=json.load(open(sys.argv[1])); sys.exit(not (e['raw']['chamfer_m'] == 0 and e['raw']['hausdorff_m'] == 0))" \
  "$WORK/self.json" && ok "a label set against itself: Chamfer 0, Hausdorff 0" || bad "self-evaluation is not 0"

# The cost estimate: 4 low-level calls per location to label, nothing for the offline proposer.
"$AONAV" pseudolabels "${COMMON[@]}" --out "$WORK/dry" --dry-run --set llm.low.provider=openai >"$WORK/dry.json" 2>&1 \
  || bad "--dry-run"
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); sys.exit(not (d['calls_max'] == 4 * $N and d['dry_run']))" \
  "$WORK/dry.json" && ok "--dry-run: 4 calls per location" || { bad "--dry-run estimate"; cat "$WORK/dry.json"; }
[ ! -e "$WORK/dry/labels.jsonl" ] && ok "--dry-run writes nothing" || bad "--dry-run wrote labels"

# Safety-checked labels must not truly collide (issue 16). At this location of builtin:1 the run's
# blind_region policy with the level views alone (sim.floor_cameras=false, AO-Planner's sensors) passes
# labels whose body touches low furniture near the feet, in space no view observes; the mesh oracle
# (executive::trulyUnsafe, no validator code) is the judge. Before the label check 4 of its 20
# safety-checked labels collided.
labels_near_furniture() {  # labels_near_furniture NAME [--set ...]: label builtin:1's 4 locations, evaluate
  local name="$1"; shift
  "$AONAV" pseudolabels --scene builtin:1 --locations 4 --headings 4 --min-spacing 0.3 --out "$WORK/$name" "$@" \
    >/dev/null 2>&1 \
    && "$AONAV" pseudolabels --evaluate "$WORK/$name" --reference "$WORK/$name/export/reference.jsonl" \
      >"$WORK/$name.json" 2>/dev/null
}
labels_near_furniture blind --set sim.floor_cameras=false || bad "the blind-region run"
python3 - "$WORK/blind.json" "$WORK/blind/labels.jsonl" <<'PY' && ok "no safety-checked label truly collides; the label check rejected the run policy's blind-region passes" || bad "a safety-checked label truly collides"
import json, sys
e = json.load(open(sys.argv[1]))
assert e["safety_checked"]["waypoints"] > 0 and e["safety_checked"]["truly_colliding"] == 0, e["safety_checked"]
checked = [w for l in open(sys.argv[2]) for w in json.loads(l)["waypoints"] if "run_verdict" in w]
assert checked and all(w["verdict"] == "rejected" and w["safe"] is None for w in checked)
assert any(w["truth"]["safe_truly_unsafe"] for w in checked)  # what the run's policy alone would have let through
PY
# Issue 23: with the shipped floor cameras the same locations' near floor is observed: the run's own
# policy already refuses what touches the furniture, and no safety-checked label truly collides.
labels_near_furniture floor || bad "the floor-camera run"
python3 - "$WORK/floor.json" "$WORK/floor/labels.jsonl" <<'PY' && ok "with floor cameras no safety-checked label truly collides and the run policy passes none that does" || bad "a floor-camera label truly collides"
import json, sys
e = json.load(open(sys.argv[1]))
assert e["safety_checked"]["waypoints"] > 0 and e["safety_checked"]["truly_colliding"] == 0, e["safety_checked"]
checked = [w for l in open(sys.argv[2]) for w in json.loads(l)["waypoints"] if "run_verdict" in w]
assert not any(w["truth"]["safe_truly_unsafe"] for w in checked), [w["truth"] for w in checked]
PY

# Bad input: exit 2 naming the option or file.
"$AONAV" pseudolabels "${BASE[@]}" --headings 2 --out "$WORK/full" --seed 4 >/dev/null 2>"$WORK/err"; code=$?
[ "$code" -eq 2 ] && grep -q "locations.json: seed" "$WORK/err" && ok "another --seed in the same folder is refused" \
  || { bad "another seed (exit $code)"; cat "$WORK/err"; }
cp "$WORK/full/config.yaml" "$WORK/config.before"
"$AONAV" pseudolabels "${COMMON[@]}" --out "$WORK/full" --set robot.radius=0.05 >/dev/null 2>"$WORK/err"; code=$?
[ "$code" -eq 2 ] && grep -q "another configuration" "$WORK/err" && cmp -s "$WORK/config.before" "$WORK/full/config.yaml" \
  && ok "a rerun with another --set in the same folder is refused, its config.yaml kept" \
  || { bad "another --set (exit $code)"; cat "$WORK/err"; }
"$AONAV" pseudolabels --scene "$WORK/no-such-scene.glb" --locations 4 --out "$WORK/dry2" --dry-run >/dev/null 2>"$WORK/err"; code=$?
[ "$code" -eq 2 ] && grep -q "no-such-scene.glb" "$WORK/err" && ok "--dry-run refuses a missing --scene" \
  || { bad "--dry-run with a missing scene (exit $code)"; cat "$WORK/err"; }
"$AONAV" pseudolabels "${COMMON[@]}" --out "$WORK/v" --views 5 >/dev/null 2>"$WORK/err"; code=$?
[ "$code" -eq 2 ] && grep -q -- "--views = 5" "$WORK/err" && ok "--views 5 is refused" || bad "--views 5 (exit $code)"
"$AONAV" pseudolabels --evaluate "$WORK/full" >/dev/null 2>"$WORK/err"; code=$?
[ "$code" -eq 2 ] && grep -q -- "--reference" "$WORK/err" && ok "--evaluate without --reference is refused" || bad "no --reference (exit $code)"
"$AONAV" pseudolabels "${BASE[@]}" --out "$WORK/h" --headings 0 >/dev/null 2>"$WORK/err"; code=$?
[ "$code" -eq 2 ] && grep -q -- "--headings = 0" "$WORK/err" && ok "--headings 0 is refused" || bad "--headings 0 (exit $code)"

[ "$fail" -eq 0 ] && echo "pseudolabels: all checks passed" || echo "pseudolabels: FAILED"
exit "$fail"
