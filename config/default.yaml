# aonav configuration: every key with its default. A file given with --config, and --set key=value,
# may change values but not add keys (a misspelt key is an error that names it). Units are SI.
map:                         # OctoMap built from the depth views (perception/README.md)
  resolution: 0.05           # voxel edge (m)
  max_range: 10.0            # beyond it rays only clear free space (m)
  min_range: 0.0             # closer returns are ignored (m)
  prob_hit: 0.7
  prob_miss: 0.4
  clamping_min: 0.1192
  clamping_max: 0.971
  occupancy_threshold: 0.5
  zero_depth: invalid        # invalid | no_return
  threads: 2
  subvoxel_evidence: false   # opt-in (4-5x the map update's time; README, The price of safety): keep,
                             # per voxel, the box of the surface its depth returns stand for (up to halfway to
                             # the neighbouring returns, to the next ray at an edge), clipped to the voxel;
                             # the validator checks the robot against those boxes, not whole voxels
  evidence_noise: 0.005      # depth noise the boxes assume (m), in [0, resolution]: simulated depth; set a
                             # real sensor's own (often 0.01-0.03 m)
  depth_proof: false         # opt-in (README, The price of safety): keep the depth views and prove free the
                             # parts of occupied voxels some view saw through with rays no farther apart than
                             # a 1/8-voxel sub-cell (512-px views within 1.6 m), in sub-cells no return reaches
                             # (margin: evidence_noise + a pixel's footprint)
  depth_proof_mb: 256        # depth images the proof keeps (MiB), in [1, 65536]; the oldest views go first
robot:                       # the checked robot cylinder (planning/README.md)
  radius: 0.1
  height: 1.5
  ground_clearance: 0.1
  padding: 0.0
validator:                   # what "free" proves (planning/README.md)
  unknown: blind_region      # blind_region: unobserved space is an obstacle except where the cameras at the
                             # robot's pose cannot look by construction (below/above the views' frustums) |
                             # occupied: an obstacle everywhere | free: traversable (proves nothing about it)
  max_floor_deviation: 0.2   # points further above/below the robot's floor are unsupported (m)
  max_piece_rise: 0.02
  first_hit_tolerance: 0.01
  floor_band: 0.2            # observed floor must lie within this of the foot height under the footprint (m);
                             # 0.2 m is Habitat's max climb, so a 10 cm step is floor and a 0.5 m drop is not
  floor_check: true          # false only for maps that never observe the floor (2D laser): drop-offs unchecked
repair:                      # OMPL repair of failing segments, under the validator's own policy
  time_budget: 0.25          # wall-time bound on all of a failing span's work (s; goal search, planning,
                             # simplification): past it the span is failed; iterations end planning first
  max_iterations: 1000       # planner iterations per span: the same detour on any machine and load while no span hits time_budget (0 = time only)
  search_margin: 1.5
  goal_search_radius: 0.5
  range: 0.0                 # RRTConnect range, 0 = OMPL's default
  on_failure: truncate       # truncate | reject
  detour_clearance: 0.05     # extra radius detours first try to keep (m): the controller turns in 15 deg
                             # steps and drifts from a path pulled tight against an obstacle
  prefix_min_length: 0.5     # receding horizon (m; 0 = off): a failed repair's proven prefix (truncated,
                             # re-validated free) at least this long is offered as that prefix ("proven
                             # prefix"): follow what is proven, look again from its end, decide again
  approach: true             # a span no detour reaches (a goal behind unobserved space) ends at the proven
                             # point nearest its goal that OMPL's RRT reached, if >= 0.25 m closer (then
                             # offered like a proven prefix); false = the failed path ends at the span's start
control:
  mode: reached_pose         # reached_pose | etpnav
  goal_tolerance: 0.125
  max_forward_run: 4
sim:
  scene: builtin:1           # a mesh file or builtin:K
  # Which axis of a scene file points up: auto (default) = y for Habitat dataset scene ids (mp3d/...,
  # hm3d/..., gibson/..., whose GLB files are y-up) and z for every other scene; y or z = that axis
  # for every scene.
  up: auto
  # Default "" (off): an episode's scene_id must be builtin:K, name sim.scene (same path or file
  # name) or be an existing mesh file (absolute or relative to the current folder). Set to Habitat's
  # scene_datasets folder (or the dataset folder itself, e.g. .../mp3d): each episode's scene_id
  # ("mp3d/{scan}/{scan}.glb", "data/scene_datasets/..." prefix dropped, HM3D and Gibson forms, any
  # relative mesh path) is resolved under it as habitat-lab does; absolute ids stand for themselves.
  scenes_dir: ""
  # Scenes a run holds in memory at once, in [1, 64]; default 2. Scenes are loaded on demand and the
  # least recently used is dropped; a run groups episodes by scene, so each is loaded once per arm.
  # A loaded scene takes several times its file size (mesh, BVH, navmesh, collision grid).
  max_cached_scenes: 2
  scale: 1.0                 # file units to metres
  # Limits on what a scene file may take before it is read (refused with exit 2 naming the key):
  max_mesh_bytes: 2147483648     # bytes of a scene file; default 2 GiB (an HM3D GLB is 100-300 MB)
  max_mesh_vertices: 50000000    # vertices, every instanced copy counted (also a PLY/OFF header's claim); default 50 M (HM3D ~ 1-10 M)
  max_mesh_triangles: 50000000   # triangles, likewise; default 50 M
  max_texture_pixels: 536870912  # texels of a scene's base colour textures, each distinct image once (3 bytes each in
                                 # memory, checked from its header before decoding); default 512 Mi (1.5 GiB)
  # Bytes of an episode / ground-truth file after gunzip (inflation stops here); default 1 GiB,
  # ~1000 x R2R-CE val_seen (1.0 MB inflated, measured) and ~70 x its train split (~15 MB, estimated
  # from val_seen's 1.3 KB per episode); parsed JSON takes several times the text in memory.
  max_episode_file_bytes: 1073741824
  view_size: 256             # AO-Planner uses 512
  camera_height: 1.25
  allow_sliding: true
  max_steps: 500
  # Floor cameras (map only): four more depth cameras at the level views' headings and height,
  # tilted floor_camera_pitch_deg toward the floor. The proposer and the PathAgent never see them;
  # the map does, so the floor within camera_height / tan(vfov / 2) of the robot (1.25 m at VLN-CE's
  # 1.25 m and 90 deg, the level views' blind region) is observed instead of assumed, and the
  # blind-region policy exempts only what no camera sees (at 45 deg and 128 px only the column
  # straight under the cameras, steeper than 89.8 deg).
  # Default true: with them the repair arm's executed mesh contacts go from 4 to 0 and its SR and
  # SPL rise on the safety-cost benchmark (README, "The price of safety"). AO-Planner itself has
  # only the level views (false reproduces it); on a robot: a downward-looking depth camera.
  floor_cameras: true
  floor_camera_pitch_deg: 45.0  # in (0, 90]
  floor_camera_size: 128        # px, square, same hfov as the level views; depth only. 512 (AO-Planner's depth
                                # size): unknown-space false alarms 5.4 -> 1.6 % on the safety-cost benchmark
                                # (README), at about 1.75x the time per episode: opt-in
affordance:
  segmenter: geometric       # geometric | semantic (simulator ground truth) | http
  url: http://127.0.0.1:8100/segment   # for http (protocol: llm/README.md)
  prompt: ground
  height_tolerance: 0.06
  max_slope_deg: 15.0
  raised_surface_rate: 0.0   # error model: tables taken as ground in this fraction of views
  seed: 1
markers:
  spacing_at_512: 50
  count: 9
  max_markers: 40
proposer:                    # the offline heuristic low level and its error model
  seed: 1
  max_waypoints: 3
  corner_cut_rate: 0.3
  wall_hug_rate: 0.2
  off_floor_rate: 0.5
llm:
  low:                       # the per-view waypoint/path call
    provider: heuristic      # heuristic | openai | gemini | replay
    base_url: https://generativelanguage.googleapis.com/v1beta
    model: gemini-1.5-pro
    api_key_env: GEMINI_API_KEY   # the NAME of the variable holding the key, never the key
    temperature: 0.0
    max_tokens: 1024
    json_mode: true
    replay_as: gemini        # for provider replay: the provider the cassette was recorded with
  high:                      # the PathAgent
    provider: heuristic      # heuristic | oracle | openai | gemini | replay
    base_url: https://api.openai.com/v1
    model: gpt-4o
    api_key_env: OPENAI_API_KEY
    temperature: 0.0
    max_tokens: 1024
    json_mode: true
    replay_as: openai
  protocol: aonav            # the PathAgent request's layout: aonav | ao-planner. aonav (default): the text, then the
                             # views' images (no detail, no labels), candidates numbered 1..k every decision, the
                             # answers' "New Planning" not fed back. ao-planner (AO-Planner's release code): each
                             # image after a label "(front) Locations {3, 4} in Image 0:" and with OpenAI's
                             # "detail": "low" (Gemini has no detail field: labels only), "Previous Planning: <the
                             # last answer's New Planning>" after the text, the shown numbers continuing across
                             # the episode's decisions (the same count in every arm: never the ids)
  retry:
    max_attempts: 4
    initial_backoff_s: 0.5
    max_backoff_s: 8.0
    jitter: 0.25
    timeout_s: 60.0
    connect_timeout_s: 10.0
    max_retry_after_s: 60.0
    max_concurrent: 8
    seed: 1
    step_deadline_s: 30.0    # model time of one step (s), in (0, 3600]: bounds attempts, backoff and Retry-After
                             # of all its calls together (a Retry-After beyond it fails the call at once), so a
                             # silent or throttling service costs a step 30 s, not max_attempts x timeout_s
  max_response_bytes: 4194304  # largest model answer body (bytes, default 4 MiB), in [1024, 1 GiB]; refused while
                               # received (answers are a few kB; a runaway one must not exhaust memory or disk)
  cassette:
    mode: "off"              # off | record | replay | replay_or_record (run and compare turn off into
                             # replay_or_record when a level calls a model: a rerun asks nothing twice)
    path: cassette.jsonl
    max_file_bytes: 268435456  # a larger cassette is refused on load (bytes, default 256 MiB), >= 1024
    max_line_bytes: 8388608    # one recorded exchange (bytes, default 8 MiB), >= 1024: a longer
                               # line is refused on load and never recorded (its request is an error)
  budget_usd: 0.0            # cap on what one run/compare spends on model calls (USD, from llm.prices; 0 = no cap):
                             # no episode starts whose expected cost would pass it; finished rows are kept, the
                             # answer says "stopped": "budget" (exit 0) and a rerun continues. Replays are free
  prices:                    # per million tokens; add your models
    gpt-4o: {input_per_mtok: 2.5, output_per_mtok: 10.0}
    gemini-1.5-pro: {input_per_mtok: 1.25, output_per_mtok: 5.0}
  prompts:                   # builtin, or a path to your own text (placeholders: config/prompts/)
    low_system: builtin
    low_user: builtin
    high_system: builtin
    high_user: builtin
    high_candidate: builtin  # one line per PathAgent candidate; the builtin line has no safety tag, so every arm
                             # sends the same prompt; config/prompts/high_level_candidate_tagged.txt adds the
                             # arm's tag ({{safety}}: unchecked | free | repaired)
    retry: builtin
safety:
  mode: repair               # off (raw LLM paths) | check (drop colliding) | repair (OMPL) | oracle (the
                             # upper bound, simulator only: repair with the scene mesh's exact judge as the
                             # validator, the repairer's checker and the guard; never a safety-layer result)
  provisional: false         # receding horizon, opt-in (check and repair arms; README, The price of safety):
                             # a raw path refused only where no view has yet looked closely enough (no depth
                             # return in the robot's volume, with map.depth_proof; or unobserved space) and
                             # proven free for at least repair.prefix_min_length is offered as proposed; the
                             # robot follows it while the execution guard proves each action on the map
                             # re-observed after every step, and decides again where the guard stops it
                             # (needs executive.guard_forward; repair.prefix_min_length 0 turns it off)
executive:
  tree: builtin              # builtin (config/trees/navigate.xml) or a path to your own v4 XML
  max_decisions: 15          # high-level decisions per episode (ETPNav on R2R-CE; AO-Planner used 5)
  guard_forward: true        # the execution guard: prove every action on the latest map before it runs, from
                             # the pose the robot really stands at (FORWARD: its sweep; TURN: in place); the
                             # first it cannot prove stops the path and FollowPath fails (not in the off arm)
  guard_padding: 0.0         # extra radius of that check (m); the simulator's navmesh is eroded on
                             # 5 cm cells and stops moves that the exact check would allow
  clear_footprint: true      # after each map update, occupied voxels lying wholly inside the robot's own
                             # cylinder drop just below the occupancy threshold (it stands there; one new hit
                             # restores them); voxels reaching outside it and unknown space are left as they are
  fallback_provider: heuristic   # low level and PathAgent used when the primary LLM keeps failing
  max_ticks_per_step: 10000  # node ticks the tree may spend between two steps of the robot (an action or a
                             # decision); the shipped tree needs under 100. A loop that never acts (num_attempts or
                             # num_cycles -1, a huge number_of_retries, a RUNNING root) ends the run with an error
                             # naming this key. [1, 1e9]
  max_tree_nodes: 10000      # nodes of the tree once SubTrees are expanded (the shipped tree has 25; SubTrees
                             # that use each other twice grow as 2^depth). [1, 1e7]
  max_transition_log_bytes: 16777216   # bytes of bt_transitions.log each episode may append (16 MiB; a 15-decision
                             # episode of the shipped tree writes about 40 KB); then one line says it was truncated
                             # and the episode logs nothing more. The same cap holds for each episode's
                             # btlog/ARM/ID.btlog (Groot2): its tree XML is always written, then transitions
                             # while it stays within the cap. [0, 2^40]
run:
  episodes: 6                # built-in episodes when --episodes is not given
  seed: 1
  min_geodesic: 4.0
  max_geodesic: 10.0
  goal_radius: 3.0           # success radius (m) of generated episodes' goals, as R2R-CE's; > 0. A warning on
                             # stderr counts the generated routes shorter than twice it
