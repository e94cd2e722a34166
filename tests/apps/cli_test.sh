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
expect 0 "core demo runs" -- "$AONAV" demo --core --out "$WORK/demo" --view-size 128
[ -s "$WORK/demo/topdown.png" ] && [ -s "$WORK/demo/topdown.svg" ] || { echo "FAIL: demo wrote no picture"; fail=1; }
python3 -c "import json,sys; sys.exit('verdict' not in json.load(open(sys.argv[1])))" "$WORK/out" \
  && echo "ok: demo --core prints one JSON document on stdout" || { echo "FAIL: demo --core stdout is not JSON"; fail=1; }
MAP="$WORK/demo/map.bt"
echo '{"points": [[1.0, 2.0, 0.0], [6.0, 2.3, 0.0]]}' >"$WORK/path.json"
expect 0 "check of a colliding path still exits 0" -- "$AONAV" check --map "$MAP" --path "$WORK/path.json"
grep -q '"collision_free"' "$WORK/out" || { echo "FAIL: check printed no verdict"; fail=1; }
expect 0 "repair" -- "$AONAV" repair --map "$MAP" --path "$WORK/path.json"
grep -q '"status"' "$WORK/out" || { echo "FAIL: repair printed no status"; fail=1; }
"$AONAV" repair --map "$MAP" --path "$WORK/path.json" >"$WORK/r1.json" 2>/dev/null
"$AONAV" repair --map "$MAP" --path "$WORK/path.json" >"$WORK/r2.json" 2>/dev/null
python3 -c "import json,sys; a,b=(json.load(open(f))['points'] for f in sys.argv[1:]); sys.exit(a!=b)" \
  "$WORK/r1.json" "$WORK/r2.json" && echo "ok: repair is reproducible" || { echo "FAIL: two repairs differ"; fail=1; }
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
# Fail closed: every answer states its policy; what the map cannot judge is an error, never a verdict.
expect 0 "check states its policy" -- "$AONAV" check --map "$MAP" --path "$WORK/path.json"
# Issue 22, item 5: the viewpoint is input; without it blind_region answers as occupied, and says so.
python3 -c "
import json,sys; p=json.load(open(sys.argv[1]))['policy']
sys.exit(p['requested_unknown_policy']!='blind_region' or p['unknown_policy']!='occupied' or p['viewpoint'] is not None
         or 'viewpoint' not in p['policy_note'] or not p['proven'] or 'radius' not in p['support_rule'])" \
  "$WORK/out" && echo "ok: policy stated (blind_region without a viewpoint answers as occupied)" \
  || { echo "FAIL: no policy, or a blind region without a viewpoint"; fail=1; }
expect 0 "check with a viewpoint" -- "$AONAV" check --map "$MAP" --path "$WORK/path.json" --viewpoint "1 2 0 0"
python3 -c "
import json,sys; p=json.load(open(sys.argv[1]))['policy']
sys.exit(p['unknown_policy']!='blind_region' or p['viewpoint']['foot']!=[1.0,2.0,0.0] or 'policy_note' in p)" \
  "$WORK/out" && echo "ok: the viewpoint given is the one stated" || { echo "FAIL: the viewpoint is not stated"; fail=1; }
# The core demo's own path (agent foot point, over the table, past its far corner), seen from the agent.
echo '{"points": [[1.4913833, 2.1364034, 0.0], [3.19, 2.436, 0.0], [3.99, 3.49, 0.0]]}' >"$WORK/table.json"
VIEW="1.4913833 2.1364034 0 0"
expect 0 "repair re-validates its output" -- "$AONAV" repair --map "$MAP" --path "$WORK/table.json" --viewpoint "$VIEW"
python3 -c "
import json,sys; r=json.load(open(sys.argv[1]))
if r['status'] != 'repaired': sys.exit(1)
json.dump({'points': r['points']}, open(sys.argv[2], 'w'))" "$WORK/out" "$WORK/repaired.json" \
  || { echo "FAIL: the colliding path was not repaired"; fail=1; }
expect 0 "check of the repaired path" -- "$AONAV" check --map "$MAP" --path "$WORK/repaired.json" --viewpoint "$VIEW"
python3 -c "import json,sys; sys.exit(not json.load(open(sys.argv[1]))['collision_free'])" "$WORK/out" \
  && echo "ok: aonav check passes what aonav repair called repaired" || { echo "FAIL: check rejects the repaired path"; fail=1; }
# Issue 22, item 1: actions --map hands out only what the execution guard proves on the map.
expect 0 "actions --map along the repaired path" -- "$AONAV" actions --map "$MAP" --path "$WORK/repaired.json" \
  --pose "$VIEW" --viewpoint "$VIEW"
python3 -c "
import json,sys; a=json.load(open(sys.argv[1])); g=a['guard']
# The controller's last steps may overshoot the proven path's end (within its goal tolerance) into
# space the map does not prove: those alone may be dropped.
sys.exit(not g['used'] or len(a['actions'])!=g['proven_actions'] or g['proven_actions']<g['planned_actions']-2
         or g['guarded_steps']!=g['proven_actions']+(1 if g['stopped'] else 0) or a['policy']['unknown_policy']!='blind_region')" \
  "$WORK/out" && echo "ok: the repaired path's actions are proven (but for an overshoot at its end)" \
  || { echo "FAIL: actions --map on the repaired path"; fail=1; }
expect 0 "actions --map through the table" -- "$AONAV" actions --map "$MAP" --path "$WORK/table.json" --pose "$VIEW" \
  --viewpoint "$VIEW"
python3 -c "
import json,sys; a=json.load(open(sys.argv[1])); g=a['guard']
sys.exit(not g['stopped'] or g['stop'] is None or len(a['actions'])!=g['proven_actions']
         or g['proven_actions']>=g['planned_actions'] or g['stop']['status']=='free')" "$WORK/out" \
  && echo "ok: actions --map stops before the table" || { echo "FAIL: actions --map let the plan into the table"; fail=1; }
expect 0 "actions without --map say they are not proven" -- "$AONAV" actions --path "$WORK/table.json" --pose "$VIEW"
python3 -c "import json,sys; g=json.load(open(sys.argv[1]))['guard']; sys.exit(g['used'])" "$WORK/out" \
  || { echo "FAIL: actions without a map claim a guard"; fail=1; }
expect 2 "actions --map with a missing map" -- "$AONAV" actions --map "$WORK/none.bt" --path "$WORK/table.json" --pose "$VIEW"
grep -q 'none.bt' "$WORK/err" || { echo "FAIL: error does not name the map"; fail=1; }
expect 2 "actions --map with a bad guard padding" -- "$AONAV" actions --map "$MAP" --path "$WORK/table.json" --pose "$VIEW" \
  --guard-padding -1
grep -q 'guard.padding' "$WORK/err" || { echo "FAIL: error does not name guard.padding"; fail=1; }
echo '{"points": [[1.0, 2.0, 0.0], [1e300, 2.0, 0.0]]}' >"$WORK/far.json"
start=$(date +%s%N)
# Issue 23: --camera-steepest states the floor cameras' steepest ray; the blind region below the
# cameras then shrinks, so the near floor the core demo's level views never saw is unknown, not assumed.
echo '{"points": [[1.4913833, 2.1364034, 0.0], [1.79, 2.1364034, 0.0]]}' >"$WORK/near.json"
expect 0 "check near the feet, level views" -- "$AONAV" check --map "$MAP" --path "$WORK/near.json" --viewpoint "$VIEW"
cp "$WORK/out" "$WORK/near_level.json"
expect 0 "check near the feet, floor cameras" -- "$AONAV" check --map "$MAP" --path "$WORK/near.json" --viewpoint "$VIEW" --camera-steepest 90
python3 -c "
import json,sys; a,b=(json.load(open(f)) for f in sys.argv[1:])
sys.exit(a['segments'][0]['status']=='unknown' or b['segments'][0]['status']!='unknown'
         or b['policy']['blind_region']['camera_steepest_deg']!=90 or a['policy']['blind_region']['camera_steepest_deg'] is not None)" \
  "$WORK/near_level.json" "$WORK/out" && echo "ok: --camera-steepest leaves the unseen near floor unknown" \
  || { echo "FAIL: --camera-steepest did not shrink the blind region"; cat "$WORK/near_level.json" "$WORK/out"; fail=1; }
expect 2 "a steepest ray past straight down" -- "$AONAV" check --map "$MAP" --path "$WORK/near.json" --viewpoint "$VIEW" --camera-steepest 95
grep -q 'camera_steepest' "$WORK/err" || { echo "FAIL: error does not name camera_steepest"; fail=1; }
expect 2 "a point far outside the map" -- "$AONAV" check --map "$MAP" --path "$WORK/far.json"
[ $(( ($(date +%s%N) - start) / 1000000 )) -lt 5000 ] || { echo "FAIL: the refusal took over 5 s"; fail=1; }
grep -q 'far.json' "$WORK/err" && grep -q 'points\[1\]' "$WORK/err" || { echo "FAIL: error does not name the file and point"; fail=1; }
expect 2 "a bad viewpoint" -- "$AONAV" check --map "$MAP" --path "$WORK/path.json" --viewpoint "1 2 nan 0"
grep -q 'viewpoint' "$WORK/err" || { echo "FAIL: error does not name --viewpoint"; fail=1; }
expect 2 "a bad iteration bound" -- "$AONAV" repair --map "$MAP" --path "$WORK/path.json" --max-iterations -1
grep -q 'repair.max_iterations' "$WORK/err" || { echo "FAIL: error does not name repair.max_iterations"; fail=1; }
expect 2 "bad pose" -- "$AONAV" actions --path "$WORK/path.json" --pose "1 2"
expect 2 "unknown subcommand" -- "$AONAV" fly
expect 2 "missing frames folder" -- "$AONAV" map --frames "$WORK/nothing" --out "$WORK/m.bt"
[ -e "$WORK/m.bt" ] && { echo "FAIL: a map was written despite the error"; fail=1; }
# Simulator commands.
expect 0 "render four views" -- "$AONAV" render --scene builtin:2 --seed 4 --view-size 64 --out "$WORK/obs"
for v in front left back right; do
  for k in rgb depth semantic; do
    [ -s "$WORK/obs/$v.$k.png" ] || { echo "FAIL: render wrote no $v.$k.png"; fail=1; }
  done
done
grep -q '"X_WC"' "$WORK/obs/observation.json" || { echo "FAIL: observation.json lacks poses"; fail=1; }
printf '1 0 0 1\n0 0 1 1\n0 -1 0 1.2\n0 0 0 1\n' >"$WORK/pose.txt"
expect 0 "render one camera" -- "$AONAV" render --scene builtin:2 --intrinsics "32 32 31.5 23.5 64 48" \
  --pose-file "$WORK/pose.txt" --depth-out "$WORK/d.png" --rgb-out "$WORK/c.png"
[ -s "$WORK/d.png" ] && [ -s "$WORK/c.png" ] || { echo "FAIL: one-camera render wrote nothing"; fail=1; }
expect 2 "render with half the one-camera options" -- "$AONAV" render --scene builtin:2 --intrinsics "1 2 3 4 5 6"
expect 2 "render bad intrinsics" -- "$AONAV" render --scene builtin:2 --intrinsics "a b c d e f" \
  --pose-file "$WORK/pose.txt" --depth-out "$WORK/x.png"
grep -q 'intrinsics' "$WORK/err" || { echo "FAIL: error does not name --intrinsics"; fail=1; }
expect 2 "render missing scene file" -- "$AONAV" render --scene "$WORK/none.glb" --out "$WORK/o2"
grep -q 'none.glb' "$WORK/err" || { echo "FAIL: error does not name the scene"; fail=1; }
expect 0 "generate episodes" -- "$AONAV" episodes --scene builtin:2 --n 3 --seed 1 --out "$WORK/e.json.gz"
[ -s "$WORK/e_gt.json.gz" ] || { echo "FAIL: episodes wrote no e_gt.json.gz beside e.json.gz"; fail=1; }
expect 0 "episodes with a goal radius longer than half of every route" -- "$AONAV" episodes --scene builtin:2 --n 3 \
  --max-geodesic 10 --goal-radius 6 --out "$WORK/wide.json.gz"
grep -q '"short_routes": 3' "$WORK/out" || { echo "FAIL: the answer does not count 3 short routes"; fail=1; }
grep -q 'warning: 3 of 3 routes are shorter than twice the goal radius' "$WORK/err" \
  || { echo "FAIL: no warning for short routes"; fail=1; }
expect 2 "episodes --goal-radius 0" -- "$AONAV" episodes --scene builtin:2 --n 1 --goal-radius 0 --out "$WORK/z.json.gz"
grep -q 'episodes.goal_radius' "$WORK/err" || { echo "FAIL: error does not name episodes.goal_radius"; fail=1; }
expect 2 "run.goal_radius=nan" -- "$AONAV" config --print --set run.goal_radius=.nan
grep -q 'run.goal_radius' "$WORK/err" || { echo "FAIL: error does not name run.goal_radius"; fail=1; }
expect 0 "episode info" -- "$AONAV" episodes --info "$WORK/e.json.gz"
grep -q '"episodes": 3' "$WORK/out" || { echo "FAIL: info does not count 3 episodes"; fail=1; }
# Predictions in Habitat's frame (y up): stand still at the start of episode 1 and stop.
python3 - "$WORK" <<'PY' || fail=1
import gzip, json, sys
work = sys.argv[1]
eps = json.load(gzip.open(work + "/e.json.gz"))["episodes"]
e = eps[0]
pred = {str(e["episode_id"]): [{"position": e["start_position"], "heading": 0.0, "stop": False},
                               {"position": e["goals"][0]["position"], "heading": 0.0, "stop": True}]}
json.dump(pred, open(work + "/pred.json", "w"))
PY
expect 0 "metrics" -- "$AONAV" metrics --episodes "$WORK/e.json.gz" --pred "$WORK/pred.json" --scene builtin:2
grep -q '"sr": 1.0' "$WORK/out" || { echo "FAIL: teleporting to the goal and stopping is not a success"; cat "$WORK/out"; fail=1; }
echo '{"999": [{"position": [0, 0, 0], "stop": true}]}' >"$WORK/badpred.json"
expect 2 "metrics for an unknown episode" -- "$AONAV" metrics --episodes "$WORK/e.json.gz" --pred "$WORK/badpred.json" --scene builtin:2
grep -q '999' "$WORK/err" || { echo "FAIL: error does not name episode 999"; fail=1; }
# Episodes without a prediction are failures and listed; no mesh: Euclidean metrics, named so.
expect 0 "metrics of 3 episodes, 1 predicted" -- "$AONAV" metrics --episodes "$WORK/e.json.gz" --pred "$WORK/pred.json" \
  --scene builtin:2
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); sys.exit(0 if d['missing_episodes']['ids'] == ['2', '3'] \
  and d['per_episode']['2']['sr'] == 0 and d['aggregate']['sr'] < 0.34 else 1)" "$WORK/out" 2>/dev/null \
  || { echo "FAIL: metrics did not score episodes 2 and 3 (no prediction) as failures"; fail=1; }
expect 0 "metrics without a mesh" -- "$AONAV" metrics --episodes "$WORK/e.json.gz" --pred "$WORK/pred.json"
grep -q '"distance": "euclidean"' "$WORK/out" && grep -q '"sr_euclidean"' "$WORK/out" && ! grep -q '"ne":' "$WORK/out" \
  || { echo "FAIL: scene-free metrics are not labelled Euclidean"; fail=1; }
expect 2 "metrics with another scene" -- "$AONAV" metrics --episodes "$WORK/e.json.gz" --pred "$WORK/pred.json" \
  --scene builtin:3
grep -q 'episode 1: scene_id "builtin:2"' "$WORK/err" || { echo "FAIL: the scene mismatch does not name episode 1"; fail=1; }
printf '# subset\n1\n' >"$WORK/ids.txt"
expect 0 "metrics of an episode subset" -- "$AONAV" metrics --episodes "$WORK/e.json.gz" --pred "$WORK/pred.json" \
  --episode-ids "$WORK/ids.txt"
grep -q '"episodes": 1,' "$WORK/out" || { echo "FAIL: --episode-ids did not keep one episode"; fail=1; }
# --scenes-dir: each scene_id resolved and loaded for geodesics (a 10 m floor, z up); RxR-CE languages in --info.
mkdir -p "$WORK/ds/scans"
printf 'ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n10 0 0\n10 10 0\n0 10 0\n3 0 1 2\n3 0 2 3\n' \
  >"$WORK/ds/scans/floor.ply"
python3 - "$WORK" <<'PY'
import json, sys
work = sys.argv[1]
def ep(i, scene):  # Habitat (x, y up, z): W (2, 2, 0) -> (2, 0, -2), W (6, 2, 0) -> (6, 0, -2)
    return {"episode_id": i, "scene_id": scene, "start_position": [2, 0, -2], "start_rotation": [0, 0, 0, 1],
            "goals": [{"position": [6, 0, -2], "radius": 3.0}], "reference_path": [[2, 0, -2], [6, 0, -2]],
            "instruction": {"instruction_text": "go", "language": "hi-IN"}}
json.dump({"episodes": [ep("1", "scans/floor.ply"), ep("2", "scans/floor.ply")]}, open(work + "/ds_e.json", "w"))
json.dump({"episodes": [ep("1", "scans/floor.ply"), ep("2", "scans/gone.ply")]}, open(work + "/ds_e2.json", "w"))
json.dump({"1": [{"position": [2, 0, -2]}, {"position": [6, 0, -2], "stop": True}]}, open(work + "/ds_pred.json", "w"))
PY
expect 0 "metrics with --scenes-dir" -- "$AONAV" metrics --episodes "$WORK/ds_e.json" --pred "$WORK/ds_pred.json" \
  --scenes-dir "$WORK/ds"
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); e=d['per_episode']; sys.exit(0 if d['distance'] == 'geodesic' \
  and e['1']['sr'] == 1 and abs(e['1']['ne']) < 0.3 and e['2']['sr'] == 0 and abs(e['2']['ne'] - 4) < 0.3 else 1)" \
  "$WORK/out" || { echo "FAIL: --scenes-dir geodesic metrics wrong"; cat "$WORK/out"; fail=1; }
expect 2 "metrics with a scene missing under --scenes-dir" -- "$AONAV" metrics --episodes "$WORK/ds_e2.json" \
  --pred "$WORK/ds_pred.json" --scenes-dir "$WORK/ds"
grep -q 'episode 2: scene_id "scans/gone.ply"' "$WORK/err" || { echo "FAIL: the missing scene is not named"; fail=1; }
# A Habitat id's mesh given as --scene loads y up, as run loads it (it loaded z up: a wall, exit 2).
mkdir -p "$WORK/ds/mp3d/fl"
printf 'ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n10 0 0\n10 0 -10\n0 0 -10\n3 0 1 2\n3 0 2 3\n' \
  >"$WORK/ds/mp3d/fl/fl.ply"
sed 's|scans/floor.ply|mp3d/fl/fl.ply|g' "$WORK/ds_e.json" >"$WORK/ds_e3.json"
expect 0 "metrics --scene with a Habitat id's y-up mesh" -- "$AONAV" metrics --episodes "$WORK/ds_e3.json" \
  --pred "$WORK/ds_pred.json" --scene "$WORK/ds/mp3d/fl/fl.ply"
python3 -c "import json,sys; e=json.load(open(sys.argv[1]))['per_episode']; sys.exit(0 if e['1']['sr'] == 1 \
  and abs(e['2']['ne'] - 4) < 0.3 else 1)" "$WORK/out" || { echo "FAIL: --scene y-up metrics wrong"; cat "$WORK/out"; fail=1; }
expect 0 "episode info of an RxR-CE style file" -- "$AONAV" episodes --info "$WORK/ds_e.json"
grep -q '"hi-IN": 2' "$WORK/out" || { echo "FAIL: episodes --info does not count the languages"; fail=1; }
printf '1\n77\n' >"$WORK/badids.txt"
expect 2 "metrics with an unknown id in --episode-ids" -- "$AONAV" metrics --episodes "$WORK/e.json.gz" \
  --pred "$WORK/pred.json" --episode-ids "$WORK/badids.txt"
grep -q 'badids.txt line 2: episode 77' "$WORK/err" || { echo "FAIL: the unknown id is not named by line"; fail=1; }
# One AO-Planner step on the rendered observation, offline proposers.
expect 0 "propose" -- "$AONAV" propose --observation "$WORK/obs" --instruction "Walk forward and stop by the table." \
  --out "$WORK/prop"
[ -s "$WORK/prop/proposal.json" ] && [ -s "$WORK/prop/front.markers.png" ] && [ -s "$WORK/prop/topdown.png" ] || {
  echo "FAIL: propose wrote no proposal/images"; fail=1; }
grep -q '"raw_verdict"' "$WORK/prop/proposal.json" || { echo "FAIL: proposal lacks verdicts"; fail=1; }
expect 2 "propose with a misspelt --set key" -- "$AONAV" propose --observation "$WORK/obs" --instruction x \
  --out "$WORK/p2" --set llm.low.provder=openai
grep -q 'llm.low.provder' "$WORK/err" || { echo "FAIL: error does not name the key"; fail=1; }
expect 2 "propose with an LLM but no key in the environment" -- env -u OPENAI_API_KEY "$AONAV" propose \
  --observation "$WORK/obs" --instruction x --out "$WORK/p3" --set llm.high.provider=openai
grep -q 'OPENAI_API_KEY' "$WORK/err" || { echo "FAIL: error does not name the variable"; fail=1; }
expect 2 "propose on a missing observation" -- "$AONAV" propose --observation "$WORK/none" --instruction x --out "$WORK/p4"
# Walking the generated ground truth scores nDTW 1 against it.
python3 - "$WORK" <<'PY' || fail=1
import gzip, json, sys
work = sys.argv[1]
gt = json.load(gzip.open(work + "/e_gt.json.gz"))
json.dump({i: [{"position": p, "heading": 0.0, "stop": k == len(g["locations"]) - 1} for k, p in enumerate(g["locations"])]
           for i, g in gt.items()}, open(work + "/gtpred.json", "w"))
PY
expect 0 "metrics of the ground truth" -- "$AONAV" metrics --episodes "$WORK/e.json.gz" --pred "$WORK/gtpred.json" \
  --scene builtin:2 --gt "$WORK/e_gt.json.gz"
python3 -c "import json,sys; a=json.load(open(sys.argv[1]))['aggregate']; sys.exit(not (a['ndtw'] > 0.999 and a['sr'] == 1))" \
  "$WORK/out" || { echo "FAIL: the ground truth does not score nDTW 1 and SR 1 against itself"; fail=1; }
expect 0 "config --print" -- "$AONAV" config --print --set safety.mode=check
grep -q 'mode: check' "$WORK/out" || { echo "FAIL: --set not reflected"; fail=1; }
# Episodes through the navigation tree, resumable.
# 128 px: at 64 px the views leave too much of the floor unobserved for the shipped support rule (the
# footprint's centre a radius from any unobserved floor) to prove a step, so no step would be chosen.
expect 0 "run two built-in episodes" -- "$AONAV" run --out "$WORK/run" --set run.episodes=2 --set sim.view_size=128 \
  --set executive.max_decisions=3
[ "$(wc -l <"$WORK/run/results.jsonl")" -eq 2 ] || { echo "FAIL: results.jsonl does not hold 2 episodes"; fail=1; }
[ -s "$WORK/run/config.yaml" ] && [ -s "$WORK/run/bt_transitions.log" ] || { echo "FAIL: run folder incomplete"; fail=1; }
[ -s "$WORK/run/episodes_gt.json.gz" ] || { echo "FAIL: run wrote no episodes_gt.json.gz beside its episodes"; fail=1; }
ls "$WORK/run/choices/episode_1/"decision_*.png >/dev/null 2>&1 || { echo "FAIL: no annotated views of chosen steps"; fail=1; }
[ "$(grep -c '^=== episode .* arm repair begins ===$' "$WORK/run/bt_transitions.log")" -eq 2 ] \
  && [ "$(grep -c '^=== episode .* arm repair ends: .* ===$' "$WORK/run/bt_transitions.log")" -eq 2 ] \
  && echo "ok: bt_transitions.log marks where each episode begins and ends" \
  || { echo "FAIL: bt_transitions.log does not mark each episode"; fail=1; }
expect 0 "rerun resumes" -- "$AONAV" run --out "$WORK/run" --set run.episodes=2 --set sim.view_size=128 \
  --set executive.max_decisions=3
grep -q "0 episode(s) to run" "$WORK/err" || { echo "FAIL: rerun did not skip finished episodes"; fail=1; }
python3 -c "import json,sys; json.load(open(sys.argv[1]))" "$WORK/out" \
  && echo "ok: run prints only JSON on stdout (progress on stderr)" || { echo "FAIL: run's stdout is not one JSON document"; fail=1; }
[ "$(wc -l <"$WORK/run/results.jsonl")" -eq 2 ] || { echo "FAIL: episodes counted twice"; fail=1; }
expect 0 "shard 1/2 of a second arm" -- "$AONAV" run --out "$WORK/run2" --episodes "$WORK/run/episodes.json.gz" \
  --safety off --shard 1/2 --set sim.view_size=64 --set executive.max_decisions=3
expect 0 "merge" -- "$AONAV" merge "$WORK/run" "$WORK/run2" --out "$WORK/merged"
[ "$(wc -l <"$WORK/merged/results.jsonl")" -eq 3 ] || { echo "FAIL: merge lost or duplicated rows"; fail=1; }
# The shards' records travel with their rows: every decision line once, predictions per arm (two arms here).
[ "$(wc -l <"$WORK/merged/decisions.jsonl")" -eq "$(cat "$WORK/run/decisions.jsonl" "$WORK/run2/decisions.jsonl" | wc -l)" ] \
  || { echo "FAIL: merge lost or duplicated decision records"; fail=1; }
python3 - "$WORK" <<'PY' && echo "ok: merge joins the shards' predictions per arm" || { echo "FAIL: merged predictions"; fail=1; }
import json, sys
w = sys.argv[1]
repair = json.load(open(w + "/merged/predictions_repair.json"))
off = json.load(open(w + "/merged/predictions_off.json"))
assert repair == json.load(open(w + "/run/predictions.json")), "repair arm differs from its run"
assert off == json.load(open(w + "/run2/predictions.json")), "off arm differs from its shard"
assert len(repair) == 2 and len(off) == 1, (len(repair), len(off))
PY
# kill -9 mid-run, then resume: no episode lost or counted twice.
"$AONAV" run --out "$WORK/kill" --set run.episodes=4 --set sim.view_size=64 --set executive.max_decisions=3 \
  >/dev/null 2>&1 &
pid=$!
for _ in $(seq 1 600); do [ -s "$WORK/kill/results.jsonl" ] && break; sleep 0.05; done
kill -9 "$pid" 2>/dev/null; wait "$pid" 2>/dev/null
"$AONAV" run --out "$WORK/kill" --set run.episodes=4 --set sim.view_size=64 --set executive.max_decisions=3 \
  >/dev/null 2>&1
python3 - "$WORK/kill/results.jsonl" <<'PY' && echo "ok: resume after kill -9" || { echo "FAIL: resume after kill -9"; fail=1; }
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip().startswith("{") and l.strip().endswith("}")]
ids = [r["episode_id"] for r in rows]
sys.exit(0 if sorted(ids) == ["1", "2", "3", "4"] else 1)
PY
python3 - "$WORK/kill" <<'PY' && echo "ok: records after kill -9 and resume" || { echo "FAIL: records after kill -9"; fail=1; }
import collections, json, sys
d = sys.argv[1]
rows = {r["episode_id"]: r for r in map(json.loads, open(d + "/results.jsonl"))}
keys = [(r["episode_id"], r["decision"]) for r in map(json.loads, open(d + "/decisions.jsonl"))]
per_episode = collections.Counter(e for e, _ in keys)
ok = len(keys) == len(set(keys)) and all(per_episode[e] == r["stats"]["decisions"] for e, r in rows.items())
ok = ok and sorted(json.load(open(d + "/predictions.json"))) == sorted(rows)
sys.exit(0 if ok else 1)
PY
# Per-decision records and VLN-CE predictions: metrics rescores the predictions as the run scored itself.
expect 0 "run two oracle episodes" -- "$AONAV" run --out "$WORK/pred" --set run.episodes=2 --set sim.view_size=64 \
  --set executive.max_decisions=8 --set llm.high.provider=oracle
expect 0 "metrics on the run's predictions" -- "$AONAV" metrics --episodes "$WORK/pred/episodes.json.gz" \
  --pred "$WORK/pred/predictions.json" --scene builtin:1
python3 - "$WORK/pred" "$WORK/out" <<'PY' && echo "ok: metrics on predictions.json agrees with the run's rows" \
  || { echo "FAIL: predictions.json rescored differently, or records malformed"; fail=1; }
import gzip, json, math, sys
d, metrics = sys.argv[1], json.load(open(sys.argv[2]))
rows = {r["episode_id"]: r for r in map(json.loads, open(d + "/results.jsonl"))}
pred = json.load(open(d + "/predictions.json"))
episodes = {str(e["episode_id"]): e for e in json.load(gzip.open(d + "/episodes.json.gz"))["episodes"]}
bad = []
if sorted(pred) != sorted(rows): bad.append("episodes differ")
for e, r in rows.items():
    for k in ("sr", "spl", "ndtw"):
        if abs(metrics["per_episode"][e][k] - r["metrics"][k]) > 1e-9: bad.append(e + " " + k)
    steps = pred[e]
    if len(steps) != r["metrics"]["steps"] + 1: bad.append(e + ": not one step per action plus the start")
    if [s["stop"] for s in steps] != [False] * (len(steps) - 1) + [r["stopped"]]: bad.append(e + ": stop flags")
    # Habitat's heading of a rotation about +y by theta, quaternion (0, sin(theta/2), 0, cos(theta/2)).
    q = episodes[e]["start_rotation"]
    theta = (2 * math.atan2(q[1], q[3])) % (2 * math.pi)
    if min(abs(steps[0]["heading"] - theta), 2 * math.pi - abs(steps[0]["heading"] - theta)) > 1e-6: bad.append(e + ": heading")
    if math.dist(steps[0]["position"], episodes[e]["start_position"]) > 0.5: bad.append(e + ": start position")
decisions = [json.loads(l) for l in open(d + "/decisions.jsonl")]
for e, r in rows.items():
    mine = [x for x in decisions if x["episode_id"] == e]
    if [x["decision"] for x in mine] != list(range(1, r["stats"]["decisions"] + 1)): bad.append(e + ": decisions")
    for x in mine:
        chosen = [c["id"] for c in x["candidates"] if c["chosen"]]
        if chosen != ([x["choice"]] if isinstance(x["choice"], int) else []): bad.append(e + ": choice")
        if any(len(c["waypoints_W"]) < 2 or "status" not in c["validator"] for c in x["candidates"]): bad.append(e + ": candidate")
        # The PathAgent saw the usable candidates numbered 1..k (issue 26); the ids stay the step's.
        shown = [c["shown_as"] for c in x["candidates"] if c["usable"]]
        if shown != list(range(1, len(shown) + 1)) or any(c["shown_as"] is not None for c in x["candidates"] if not c["usable"]):
            bad.append(e + ": shown_as")
print(bad) if bad else None
sys.exit(1 if bad else 0)
PY
# A run killed between an episode's records and its result row: the rerun drops the records and runs it again.
grep -v '"episode_id":"2"' "$WORK/pred/results.jsonl" >"$WORK/pred/kept" && mv "$WORK/pred/kept" "$WORK/pred/results.jsonl"
expect 0 "rerun after losing a result row" -- "$AONAV" run --out "$WORK/pred" --set run.episodes=2 --set sim.view_size=64 \
  --set executive.max_decisions=8 --set llm.high.provider=oracle
grep -q "dropped .* line(s) of .*decisions.jsonl" "$WORK/err" || { echo "FAIL: the rerun did not say it dropped records"; fail=1; }
python3 - "$WORK/pred" <<'PY' && echo "ok: no decision or trajectory recorded twice after a rerun" \
  || { echo "FAIL: records duplicated after a rerun"; fail=1; }
import collections, json, sys
d = sys.argv[1]
rows = {r["episode_id"]: r for r in map(json.loads, open(d + "/results.jsonl"))}
keys = [(r["episode_id"], r["decision"]) for r in map(json.loads, open(d + "/decisions.jsonl"))]
count = collections.Counter(e for e, _ in keys)
lines = [json.loads(l)["episode_id"] for l in open(d + "/predictions.jsonl")]
ok = sorted(rows) == ["1", "2"] and len(keys) == len(set(keys)) and sorted(lines) == ["1", "2"]
ok = ok and all(count[e] == r["stats"]["decisions"] for e, r in rows.items())
ok = ok and sorted(json.load(open(d + "/predictions.json"))) == ["1", "2"]
sys.exit(0 if ok else 1)
PY
expect 2 "bad shard" -- "$AONAV" run --out "$WORK/run3" --shard 3/2
printf '2\n' >"$WORK/ids2.txt"
expect 0 "run an episode subset" -- "$AONAV" run --out "$WORK/sub" --episodes "$WORK/run/episodes.json.gz" \
  --episode-ids "$WORK/ids2.txt" --safety off --set sim.view_size=64 --set executive.max_decisions=3
[ "$(grep -c '"episode_id":"2"' "$WORK/sub/results.jsonl")" -eq 1 ] && [ "$(wc -l <"$WORK/sub/results.jsonl")" -eq 1 ] \
  || { echo "FAIL: run --episode-ids did not run exactly episode 2"; fail=1; }
expect 2 "compare with an unknown id in --episode-ids" -- "$AONAV" compare --arms off --out "$WORK/cmp3" \
  --episodes "$WORK/run/episodes.json.gz" --episode-ids "$WORK/badids.txt"
grep -q 'badids.txt line 2: episode 77' "$WORK/err" || { echo "FAIL: compare does not name the unknown id"; fail=1; }
expect 0 "compare two arms" -- "$AONAV" compare --arms off,repair --out "$WORK/cmp" --set run.episodes=2 \
  --set sim.view_size=64 --set executive.max_decisions=3 --set llm.high.provider=oracle
for f in summary.json summary.md results.csv; do [ -s "$WORK/cmp/$f" ] || { echo "FAIL: compare wrote no $f"; fail=1; }; done
grep -q '"repair"' "$WORK/cmp/summary.json" || { echo "FAIL: summary lacks the repair arm"; fail=1; }
ls "$WORK/cmp/pictures/"episode_*.png >/dev/null 2>&1 || { echo "FAIL: no pictures"; fail=1; }
python3 - "$WORK/out" "$WORK/cmp" <<'PY' && echo "ok: compare prints one JSON document; pictures share the scene's crop; columns defined" \
  || { echo "FAIL: compare's stdout, pictures or table definitions"; fail=1; }
import json, os, re, sys
import xml.etree.ElementTree as ET
answer, d = json.load(open(sys.argv[1])), sys.argv[2]
ok = set(answer["summary"]["arms"]) == {"off", "repair"} and all(os.path.isfile(f) for f in answer["files"]["pictures"])
svgs = [f for f in answer["files"]["pictures"] if f.endswith(".svg")]
def map_size(f):  # the map's rectangle (unobserved grey), below the title band
    rect = next(e for e in ET.parse(f).iter("{http://www.w3.org/2000/svg}rect") if e.get("fill") == "rgb(170,170,170)")
    return rect.get("width"), rect.get("height")
ok = ok and len(svgs) == 2 and len({map_size(f) for f in svgs}) == 1  # both in builtin:1: one crop, one scale
md = open(d + "/summary.md").read()
header = next(l for l in md.splitlines() if l.startswith("| arm |"))
columns = [c.strip() for c in header.strip("|").split("|")]
ok = ok and all("- **" + c + "**" in md or "**" + c + "**" in md for c in columns)
ok = ok and "repaired truly colliding" in columns and "caught" in columns and "validator misses" in columns
sys.exit(0 if ok else 1)
PY
# The same folder compared again on a subset: its summary holds the subset only (it averaged every row).
expect 0 "compare a subset in a folder holding more" -- "$AONAV" compare --arms off,repair --out "$WORK/cmp" \
  --episode-ids "$WORK/ids2.txt" --set sim.view_size=64 --set executive.max_decisions=3 --set llm.high.provider=oracle
python3 -c "import json,sys; a=json.load(open(sys.argv[1]))['arms']; sys.exit(0 if a['off']['episodes'] == 1 \
  and a['repair']['episodes'] == 1 else 1)" "$WORK/cmp/summary.json" \
  && grep -q 'episode 1 is not in this comparison' "$WORK/err" && echo "ok: compare summarises only its episodes" \
  || { echo "FAIL: compare averaged rows of other episodes"; cat "$WORK/cmp/summary.json" | head -c 600; fail=1; }
expect 2 "compare with a bad arm" -- "$AONAV" compare --arms off,maybe --out "$WORK/cmp2"
# Collision regression cases.
CASES="$(dirname "$0")/../regression/cases"
expect 0 "regress the shipped corner-cutting cases" -- "$AONAV" regress "$CASES" --tag corner_cutting \
  --report "$WORK/regress.json"
grep -q '"regressions": 0' "$WORK/regress.json" || { echo "FAIL: report lacks regressions: 0"; fail=1; }
expect 0 "corpus" -- "$AONAV" corpus --out "$WORK/corpus"
[ "$(ls "$WORK/corpus" | wc -l)" -ge 30 ] || { echo "FAIL: corpus has fewer than 30 cases"; fail=1; }
expect 2 "corpus never overwrites" -- "$AONAV" corpus --out "$WORK/corpus"
cp -r "$WORK/corpus/thin-legs-1" "$WORK/broken"
sed -i 's/verdict: collision/verdict: free/' "$WORK/broken/expect.yaml"
expect 1 "a broken expectation is a regression" -- "$AONAV" regress "$WORK/broken" --report "$WORK/broken.json"
grep -q 'expected free' "$WORK/out" || { echo "FAIL: regress did not name the broken expectation"; fail=1; }
expect 0 "--update records the current behaviour" -- "$AONAV" regress "$WORK/broken" --update --report "$WORK/b2.json"
expect 0 "and then it passes" -- "$AONAV" regress "$WORK/broken" --report "$WORK/b3.json"
echo "colour: red" >>"$WORK/broken/case.yaml"
expect 1 "a bad case file is an error that names the key" -- "$AONAV" regress "$WORK/broken" --report "$WORK/b4.json"
grep -q 'colour' "$WORK/out" || { echo "FAIL: regress did not name the bad key"; fail=1; }
expect 2 "regress of a folder without cases" -- "$AONAV" regress "$WORK/run"
expect 0 "run --capture-failures" -- "$AONAV" run --out "$WORK/cap" --set run.episodes=1 --set sim.view_size=64 \
  --set executive.max_decisions=3 --safety off --set proposer.corner_cut_rate=1 --capture-failures "$WORK/captured"
grep -q "captured" "$WORK/err" || { echo "FAIL: run did not report captured cases"; fail=1; }
if ls "$WORK/captured"/*/case.yaml >/dev/null 2>&1; then
  "$AONAV" regress "$WORK/captured" --report "$WORK/cap.json" >/dev/null 2>&1
  python3 -c "import json,sys; r=json.load(open(sys.argv[1])); sys.exit(any(c['status']=='error' for c in r['cases']))" \
    "$WORK/cap.json" && echo "ok: captured cases run" || { echo "FAIL: captured cases do not run"; fail=1; }
fi
# Issue 11: every refusal is "aonav <command>: error: ..." with exit 2; answers never hold null numbers.
expect 2 "unknown command" -- "$AONAV" no-such-command
grep -q "unknown command 'no-such-command'" "$WORK/err" || { echo "FAIL: the unknown command is not named"; fail=1; }
expect 2 "actions with a nan pose" -- "$AONAV" actions --path "$WORK/path.json" --pose "nan 2 0 0"
grep -q "aonav actions: error: --pose" "$WORK/err" || { echo "FAIL: the nan pose is not named"; fail=1; }
expect 0 "actions state where they end" -- "$AONAV" actions --path "$WORK/path.json" --pose "1 2 0 0"
python3 -c "import json,sys; a=json.load(open(sys.argv[1])); sys.exit(a['truncated'] or not a['end_distance_m'] <= 0.125 or None in a['final_pose'])" \
  "$WORK/out" && echo "ok: actions reach the end and say so" || { echo "FAIL: actions answer lacks its end"; fail=1; }
expect 2 "render --depth-out without .png" -- "$AONAV" render --scene builtin:1 --intrinsics "32 32 15.5 15.5 32 32" \
  --pose-file "$WORK/path.json" --depth-out "$WORK/depth.tiff"
grep -q -- "--depth-out" "$WORK/err" || { echo "FAIL: --depth-out not named"; fail=1; }
exit $fail
