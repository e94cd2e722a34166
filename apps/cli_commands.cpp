// SPDX-License-Identifier: Apache-2.0
// The commands of the aonav CLI, one function each: it declares the command's options on the app and returns
// the runner that executes it once the command line is parsed (main.cpp runs the one given).
#include "cli_commands.hpp"

#include <algorithm>
#include <memory>
#include <string>
#include <thread>

#include "commands.hpp"
#include "compare_command.hpp"
#include "propose_command.hpp"
#include "pseudolabels_command.hpp"
#include "regress_command.hpp"
#include "run_command.hpp"
#include "safety_cost_command.hpp"
#include "sim_commands.hpp"
#include "tree_command.hpp"

namespace aonav::apps {
namespace {


// The validator's options: robot, unknown-space policy, viewpoint, floor.
void addValidatorOptions(CLI::App& cmd, CheckOptions& o) {
  auto& robot = o.validator.robot;
  cmd.add_option("--radius", robot.radius, "robot radius (m)")->capture_default_str();
  cmd.add_option("--height", robot.height, "robot height (m)")->capture_default_str();
  cmd.add_option("--clearance", robot.ground_clearance,
                 "checked volume starts this far above the floor the robot stands on (m)")
      ->capture_default_str();
  cmd.add_option("--padding", robot.padding, "safety margin on radius and height (m)")
      ->capture_default_str();
  cmd.add_option_function<std::string>(
         "--unknown",
         [&o](const std::string& v) { o.validator.unknown = aonav::planning::parseUnknownSpace(v); },
         "unknown space: blind_region (default: an obstacle except where the cameras at --viewpoint cannot look; "
         "without --viewpoint it answers as occupied) | occupied | free (traversable: proves nothing about it)");
  cmd.add_option("--camera-height", o.validator.camera_height,
                 "camera height above the foot point, for the blind region (m)")
      ->capture_default_str();
  cmd.add_option("--camera-vfov", o.validator.camera_vfov_deg,
                 "vertical field of view of the views, for the blind region (deg)")
      ->capture_default_str();
  cmd.add_option_function<double>(
      "--camera-steepest", [&o](double deg) { o.validator.camera_steepest_deg = deg; },
      "the steepest downward ray any camera saw (deg below the horizontal, in (0, 90]; floor cameras at 45 deg and "
      "128 px: 89.8): below the cameras only what is steeper stays blind (default: the level views alone, "
      "their pyramid)");
  cmd.add_option("--floor-band", o.validator.floor_band,
                 "floor is an occupied voxel within this of the foot height (m); every voxel column nearer than "
                 "the radius plus one voxel to the footprint's centre must hold floor")
      ->capture_default_str();
  cmd.add_option("--viewpoint", o.viewpoint,
                 "where the cameras stood, \"x y z yaw\" (foot point, heading of the front view): the blind region "
                 "of four level views there (default none: blind_region then answers as occupied, and says so)");
  cmd.add_flag("--no-floor-check", o.no_floor_check,
               "do not require observed floor (maps that never see the floor, e.g. 2D laser): drop-offs unchecked");
  cmd.add_option("--max-floor-deviation", o.validator.max_floor_deviation,
                 "points further than this above/below the first point are unsupported (m)")
      ->capture_default_str();
}

void addRobotOptions(CLI::App& cmd, CheckOptions& o) {
  cmd.add_option("--map", o.map, "OctoMap file (.bt or .ot), z up")->required();
  cmd.add_option("--path", o.path, "PATH.json: {\"points\": [[x, y, z], ...]} foot points")
      ->required();
  addValidatorOptions(cmd, o);
}

void addSceneOptions(CLI::App& cmd, std::string& scene, sim::MeshLoadParams& load, bool required) {
  auto* opt = cmd.add_option("--scene", scene, "scene mesh (PLY, OBJ, glTF/GLB, COLLADA...) or builtin:K");
  if (required) opt->required();
  cmd.add_option_function<std::string>(
      "--up", [&load](const std::string& v) { load.up = sim::parseUpAxis(v); },
      "up axis of the mesh file: z (default) or y (Habitat/MP3D GLB)");
  cmd.add_option("--scale", load.scale, "file units to metres (0.0254 for inches)")->capture_default_str();
}

void addConfigOptions(CLI::App& cmd, std::string& file, std::vector<std::string>& sets) {
  cmd.add_option("--config", file, "YAML config file (default: the built-in config/default.yaml)");
  cmd.add_option("--set", sets, "override one key, e.g. --set llm.low.provider=openai (repeatable)");
}

void addConfigOptions(CLI::App& cmd, ConfigOptions& o) { addConfigOptions(cmd, o.file, o.sets); }

}  // namespace

Runner addMapCommand(CLI::App& app) {
  auto options = std::make_shared<MapOptions>();
  MapOptions& map_options = *options;
  auto* map = app.add_subcommand("map", "build an OctoMap from a 3DMatch/7-Scenes frame folder");
  map->add_option("--frames", map_options.frames,
                  "folder with camera-intrinsics.txt and seq-*/frame-*.depth.png + .pose.txt")
      ->required();
  map->add_option("--resolution", map_options.map.resolution, "voxel size (m)")
      ->capture_default_str();
  map->add_option("--max-range", map_options.map.max_range,
                  "sensor range (m); beyond it rays only clear free space")
      ->capture_default_str();
  map->add_option("--min-range", map_options.map.min_range, "closer returns are ignored (m)")
      ->capture_default_str();
  map->add_option("--depth-scale", map_options.depth_scale, "metres per depth PNG unit")
      ->capture_default_str();
  map->add_option("--threads", map_options.map.threads, "ray traversal threads")
      ->capture_default_str();
  map->add_option("--out", map_options.out, "output map (.bt or .ot)")->required();
  return [options]() { return runMap(*options); };
}

Runner addCheckCommand(CLI::App& app) {
  auto options = std::make_shared<CheckOptions>();
  CheckOptions& check_options = *options;
  auto* check = app.add_subcommand(
      "check", "validate a path: per-segment free|collision|unknown|unsupported (JSON on stdout)");
  addRobotOptions(*check, check_options);
  return [options]() { return runCheck(*options); };
}

Runner addRepairCommand(CLI::App& app) {
  auto options = std::make_shared<CheckOptions>();
  CheckOptions& repair_options = *options;
  auto* repair = app.add_subcommand(
      "repair", "repair the failing segments of a path with OMPL, keeping the rest (JSON)");
  addRobotOptions(*repair, repair_options);
  repair->add_option("--time-budget", repair_options.repair.time_budget,
                     "wall-time cap per failing span (s)")
      ->capture_default_str();
  repair->add_option("--max-iterations", repair_options.repair.max_iterations,
                     "planner iterations per span (0 = time cap only; with the clearance attempt and the "
                     "approach a span may use up to 1.75 times it); the same output on any load")
      ->capture_default_str();
  repair->add_flag_function(
      "--no-approach", [&repair_options](std::int64_t) { repair_options.repair.approach = false; },
      "a span no detour reaches ends at its start (repair.approach: false); by default it ends at the "
      "proven point nearest its goal that OMPL's RRT reached, if at least 0.25 m closer");
  repair->add_option_function<std::string>(
      "--on-failure",
      [&repair_options](const std::string& v) {
        repair_options.repair.on_failure = aonav::planning::parseRepairFailurePolicy(v);
      },
      "truncate (keep up to the last safe point, or the approach toward the failing span's goal, "
      "default) | reject (return the input)");
  return [options]() { return runRepair(*options); };
}

Runner addActionsCommand(CLI::App& app) {
  auto options = std::make_shared<ActionsOptions>();
  ActionsOptions& actions_options = *options;
  auto* actions = app.add_subcommand(
      "actions", "convert a path into VLN-CE actions (TURN_LEFT/TURN_RIGHT 15 deg, FORWARD 0.25 m)");
  actions->add_option("--path", actions_options.path, "PATH.json")->required();
  actions->add_option("--pose", actions_options.pose, "current pose \"x y z yaw\" (m, rad)")
      ->required();
  actions->add_option_function<std::string>(
      "--mode",
      [&actions_options](const std::string& v) {
        actions_options.controller.mode = aonav::control::parseControllerMode(v);
      },
      "reached_pose (default: re-aim from the pose actions really reach) | etpnav");
  actions->add_flag("--stop", actions_options.controller.stop_at_end, "append STOP at the end");
  actions->add_option("--map", actions_options.guard.map,
                      "OctoMap (.bt/.ot): emit only the actions the execution guard proves on it, each FORWARD's "
                      "sweep from the pose the robot really reaches and each TURN in place; the answer says where it "
                      "stopped and why (the validator options below apply)");
  actions->add_option("--guard-padding", actions_options.guard_padding,
                      "extra radius and height of the guard's check (m), with --map")
      ->capture_default_str();
  addValidatorOptions(*actions, actions_options.guard);
  return [options]() { return runActions(*options); };
}

Runner addDemoCommand(CLI::App& app) {
  struct Demo {
    DemoOptions options;
    bool core = false;
    int episodes = 12;
  };
  auto state = std::make_shared<Demo>();
  DemoOptions& demo_options = state->options;
  bool& demo_core = state->core;
  int& demo_episodes = state->episodes;
  auto* demo = app.add_subcommand(
      "demo", "the built-in default: compare off/check/repair on generated apartments and episodes with the "
              "offline proposers (oracle PathAgent): the table and targets on stderr, a JSON answer on stdout; --core "
              "shows the geometric safety core on one room instead");
  demo->add_option("--out", demo_options.out, "output folder")->capture_default_str();
  demo->add_option("--seed", demo_options.seed, "scene / episode seed")->capture_default_str();
  demo->add_option("--episodes", demo_episodes, "episodes per arm")->capture_default_str()->check(CLI::Range(1, 1000));
  demo->add_flag("--core", demo_core, "only the core demo: views -> OctoMap -> check -> repair -> actions");
  demo->add_option("--view-size", demo_options.view_size, "core demo view size (px)")
      ->capture_default_str()
      ->check(CLI::Range(32, 2048));
  return [state]() {
    if (state->core) return runDemo(state->options);
    const std::string episodes = std::to_string(state->episodes);
    const std::string seed = std::to_string(state->options.seed);
    CompareOptions c;
    c.out = state->options.out;
    c.config.sets = {"llm.high.provider=oracle", "run.episodes=" + episodes, "run.seed=" + seed,
                     "sim.scene=builtin:" + seed};
    return runDemoCompare(c, "aonav demo: off / check / repair on " + episodes + " generated episodes in builtin:" +
                                 seed + " (heuristic low level with its error model, oracle PathAgent)");
  };
}

Runner addBenchCommand(CLI::App& app) {
  auto options = std::make_shared<BenchOptions>();
  BenchOptions& bench_options = *options;
  auto* bench = app.add_subcommand(
      "bench", "measure the core against its anchors in one run, same work and threads on both sides (table, "
               "then a JSON line; progress on stderr)");
  bench->footer(
      "Figures, each beside its anchor:\n"
      "  map update   4 views of 256^2, 512^2, 1024^2 (demo room, 5 cm) at 1 and 2 threads, warm (builder cleared)\n"
      "               and cold (new builder), vs OctoMap insertPointCloud(discretize=true) on the same points\n"
      "               (1 thread); voxel agreement with it; at 512^2 also vs discretize=false\n"
      "  swept check  random 0.5-3 m segments on the 512^2 map, exact sweep vs FCL cylinders every 2, 5, 10 cm,\n"
      "               equal work (collisions only on both sides): ratio, collisions the samples miss, and any\n"
      "               the exact sweep misses (must be 0); then the same segments under the shipped unknown-space\n"
      "               policy (the views' blind region) without and with the shipped floor check: their time over\n"
      "               the collisions-only sweep is what the policy and the floor check cost (not in the ratio).\n"
      "               Every pass runs --repeats times in turn, each on a new validator; times are medians\n"
      "  repair       shipped defaults (blind_region) on maps seen along an apartment route; failing spans from\n"
      "               the robot to standable points 0.5-3 m away; a grid search with the same validator decides\n"
      "               whether a path exists: solved fraction where one does, p50/p95/max per span vs the budget\n"
      "  decision     map update + proposal step + controller (offline proposers, no model time) along a long\n"
      "               route at 4x256^2 and 4x512^2 under the shipped settings: median and p95 of decisions 2..N,\n"
      "               first decision on a new map; and at 4x256^2 on one thread: map.threads 1 and every thread\n"
      "               of the decision (the proposal step's pool) pinned to one CPU\n"
      "  scaling      decisions 1, 25, 50, 100 of a route through a large apartment (25 m; 50 decisions with\n"
      "               --quick), shipped settings, the route walked --walks times, each walk on a new map with\n"
      "               new proposers (the same model answers, so the same work at each decision); each\n"
      "               figure is the median over the walks of that decision. decision_flat_ratio is the largest,\n"
      "               over k = 2..N, of decision k's median / the warm baseline (the median of decisions 2-5's\n"
      "               medians; decision 1 runs on a new, cold builder and is reported beside it as\n"
      "               decision_flat_cold_first_ms/_ratio, not in the ratio): a scheduler hiccup hits one walk\n"
      "               and is outvoted (with 3 or more walks; with 2 the smaller time counts), growth with the\n"
      "               map shows in every walk and stays. Equal work: decision 1's observation replayed (its\n"
      "               first map update + proposal step + controller, with new proposers: the same model answers)\n"
      "               on 3 copies of a map of the views of decisions 1..k moved beyond the reach of its rays (a\n"
      "               map of decision k's size with nothing near decision 1's pose), for k = 1, 25, 50, 100 (not\n"
      "               100 with --quick), on --walks walks of their own after the timed ones (each renders and\n"
      "               maps the route again): what the map's size alone costs, the work being decision 1's (the\n"
      "               route sees other rooms at each decision). decision_equal_work_ratio is the\n"
      "               largest replay at k > 1 over the one at k = 1 (medians over copies and walks; 0 = no\n"
      "               ratio), decision_equal_work_map_ratio and _proposal_ratio the parts'; per k,\n"
      "               scaling_equal_work_K_{ms,map_update_ms,proposal_ms,map_leaves} and _work (what the\n"
      "               first walk's replay did: rays, voxel updates, clamped skips, candidates, verdicts,\n"
      "               repairs, choice, a hash of every offered path), _same_work_walks the walks whose replay\n"
      "               did k = 1's work; decision_equal_work_same_work says every replay did it, and\n"
      "               decision_equal_work_matches_route that the replays at k = 1 did the route's decision 1's\n"
      "  render, llm  textured vs untextured rendering; four concurrent 300 ms loopback model calls\n"
      "  overlap      decisions at 4x256^2 with a loopback model answering every call in 300 ms, the map update\n"
      "               overlapped with the low-level calls (as the tree runs it) vs sequential (map, then step):\n"
      "               wall time, model wait and the map update time hidden (6 decisions, 3 with --quick)\n"
      "  throughput   this aonav run as `aonav compare` (arms off, check, repair; heuristic low level, oracle\n"
      "               PathAgent, no model) on --compare-episodes generated episodes in builtin:SEED, in a\n"
      "               temporary folder: episodes per hour per core = episodes / its CPU hours (user + system),\n"
      "               each episode run in all three arms (the decisions they took beside it); the projected\n"
      "               wall time of R2R-CE val_unseen = 1839 / (episodes per hour per core x busy shards), one\n"
      "               --shard process per core (on 2 cores and on 8 machines of 2 cores); a shard takes whole\n"
      "               scans, so busy shards = min(cores x machines, 11 scans): more than 6 machines of 2 cores\n"
      "               gain nothing. It assumes scans of equal size (the shard with the largest scan bounds the\n"
      "               wall time) and runs offline on a small generated scene (MP3D scenes render slower,\n"
      "               episodes run longer, a real model adds its latency to every decision), so it is a lower\n"
      "               bound; it adds under a minute to the bench\n"
      "Then the load average at start and end, and the targets of issue 24, each beside its figure as met or\n"
      "NOT MET: map update 4x512^2 at 1 thread >= 30x OctoMap discretize warm, >= 15x cold; decision 4x256^2 on\n"
      "one thread median <= 15 ms (p95 beside it); decision_flat_ratio (over the warm decisions 2-5) <= 1.1, the\n"
      "equal-work ratio beside it; repair p95 <= 20 ms and every\n"
      "span solved where the oracle finds a path; swept check >= 15x FCL at 2 cm (equal work). The last line\n"
      "is JSON with every figure and target_*_met for each target (issue 13's *_target_met stay for older\n"
      "runs). When the load average at the start exceeds half the hardware threads, a warning (stdout and\n"
      "stderr) says absolute figures are not comparable with an idle machine's, and the JSON has\n"
      "\"absolute_figures_comparable\": false; ratios against anchors run in the same process still are.");
  bench->add_option("--seed", bench_options.seed, "scene and sample seed")->capture_default_str();
  bench->add_option("--repeats", bench_options.repeats, "runs of each map measurement and of each side of the swept check (medians)")
      ->capture_default_str()
      ->check(CLI::Range(1, 50));
  bench->add_option("--segments", bench_options.segments, "swept-check segments")
      ->capture_default_str()
      ->check(CLI::Range(10, 100000));
  bench->add_option("--repair-decisions", bench_options.repair_decisions,
                    "route decisions whose maps repair spans are drawn on (3 spans each)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  bench->add_option("--decisions", bench_options.decisions, "decisions of the 4x256^2 route (half at 4x512^2)")
      ->capture_default_str()
      ->check(CLI::Range(2, 1000));
  bench->add_option("--walks", bench_options.walks,
                    "walks of the large apartment's route (the flat ratio's repeats; 3 or more outvote a hiccup)")
      ->capture_default_str()
      ->check(CLI::Range(1, 20));
  bench->add_option("--compare-episodes", bench_options.compare_episodes,
                    "generated episodes of the throughput run (each in three arms)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  bench->add_flag("--quick", bench_options.quick,
                  "a quick run: no 1024^2 map, a 50-decision scaling route and, unless given, --repeats 1 "
                  "--segments 200 --repair-decisions 8 --decisions 12 --compare-episodes 3 (figures less stable)");
  return [options, bench]() {
    if (options->quick) {  // options given explicitly win over --quick's
      if (!bench->count("--repeats")) options->repeats = 1;
      if (!bench->count("--segments")) options->segments = 200;
      if (!bench->count("--repair-decisions")) options->repair_decisions = 8;
      if (!bench->count("--decisions")) options->decisions = 12;
      if (!bench->count("--compare-episodes")) options->compare_episodes = 3;
    }
    return runBench(*options);
  };
}

Runner addRenderCommand(CLI::App& app) {
  auto options = std::make_shared<RenderOptions>();
  RenderOptions& render_options = *options;
  auto* render = app.add_subcommand(
      "render", "ray-cast a scene: one camera (--intrinsics --pose-file --depth-out) or the four "
                "views of an observation (--out DIR)");
  addSceneOptions(*render, render_options.scene, render_options.load, true);
  render->add_option("--intrinsics", render_options.intrinsics, "one camera: \"fx fy cx cy W H\"");
  render->add_option("--pose-file", render_options.pose_file,
                     "one camera: 4x4 camera-to-world (row-major, OpenCV axes) in the file's frame");
  render->add_option("--depth-out", render_options.depth_out, "one camera: uint16 mm depth PNG (0 = no surface)");
  render->add_option("--rgb-out", render_options.rgb_out, "one camera: colour PNG");
  render->add_option("--agent-pose", render_options.agent_pose, "four views: \"x y z yaw\" in W (z up)");
  render->add_option("--seed", render_options.seed, "four views: random navigable pose from this seed")
      ->capture_default_str();
  render->add_option("--out", render_options.out,
                     "four views: folder for {front,left,back,right}.{rgb,depth,semantic}.png + observation.json");
  render->add_option("--view-size", render_options.view_size, "four views: width = height (px)")
      ->capture_default_str();
  return [options]() { return runRender(*options); };
}

Runner addEpisodesCommand(CLI::App& app) {
  auto options = std::make_shared<EpisodesOptions>();
  EpisodesOptions& episodes_options = *options;
  auto* episodes = app.add_subcommand(
      "episodes",
      "generate R2R-CE episodes for a scene (--out E.json.gz; E_gt.json.gz beside it) or summarise a file (--info)");
  addSceneOptions(*episodes, episodes_options.scene, episodes_options.load, false);
  episodes->add_option("--n", episodes_options.gen.count, "episodes to generate")->capture_default_str();
  episodes->add_option("--seed", episodes_options.gen.seed, "sampling seed")->capture_default_str();
  episodes->add_option("--min-geodesic", episodes_options.gen.min_geodesic, "(m)")->capture_default_str();
  episodes->add_option("--max-geodesic", episodes_options.gen.max_geodesic, "(m)")->capture_default_str();
  episodes->add_option("--goal-radius", episodes_options.gen.goal_radius,
                       "success radius of the goals (m, > 0; R2R-CE's is 3); a warning counts routes shorter than "
                       "twice it")
      ->capture_default_str();
  episodes->add_option("--out", episodes_options.out, "E.json.gz (or .json)");
  episodes->add_option("--info", episodes_options.info, "summarise an episode file");
  return [options]() { return runEpisodes(*options); };
}

Runner addMetricsCommand(CLI::App& app) {
  auto options = std::make_shared<MetricsOptions>();
  MetricsOptions& metrics_options = *options;
  auto* metrics = app.add_subcommand(
      "metrics", "VLN-CE metrics of predictions {episode_id: [{position, heading, stop}, ...]} (Habitat frame)");
  metrics->add_option("--episodes", metrics_options.episodes, "R2R-CE or RxR-CE episode file")->required();
  metrics->add_option("--pred", metrics_options.predictions, "predictions JSON")->required();
  metrics->add_option("--gt", metrics_options.ground_truth,
                      "{split}_gt.json.gz: nDTW/SDTW against its locations (default: each episode's reference_path)");
  addSceneOptions(*metrics, metrics_options.scene, metrics_options.load, false);
  metrics->add_option("--scenes-dir", metrics_options.scenes_dir,
                      "scene dataset folder: each episode's scene_id (mp3d/{scan}/{scan}.glb...) is resolved and "
                      "loaded under it for geodesics (Habitat ids y up unless --up)");
  metrics->add_option("--episode-ids", metrics_options.episode_ids,
                      "score only these episodes: one id per line (# comments) or a JSON list (default: all)");
  metrics->add_option("--max-steps", metrics_options.max_steps,
                      "VLN-CE's step limit: a longer prediction is cut after this many actions")
      ->capture_default_str();
  metrics->footer("Without --scene or --scenes-dir no mesh is needed: NE, SR, OSR, SPL and SDTW are Euclidean and "
                  "named *_euclidean; nDTW, path length and collisions are the same either way. Episodes without a "
                  "prediction count as failures and are listed (missing_episodes).\n");
  return [options, metrics]() {
    options->up_given = metrics->count("--up") > 0;
    return runMetrics(*options);
  };
}

Runner addProposeCommand(CLI::App& app) {
  auto options = std::make_shared<ProposeOptions>();
  ProposeOptions& propose_options = *options;
  auto* propose = app.add_subcommand(
      "propose", "one AO-Planner step on an observation folder: masks, markers, low-level calls, unprojection, "
                 "validation, repair, PathAgent; writes annotated images and proposal.json; exits 3 when every model call "
                 "of the step failed (status llm_failed in proposal.json)");
  propose->add_option("--observation", propose_options.observation, "folder written by aonav render --out")->required();
  propose->add_option("--instruction", propose_options.instruction, "the navigation instruction")->required();
  propose->add_option("--out", propose_options.out, "output folder")->required();
  propose->add_option("--goal", propose_options.goal, "\"x y z\" goal in W, for the oracle PathAgent");
  addConfigOptions(*propose, propose_options.config);
  return [options]() { return runPropose(*options); };
}

Runner addRunCommand(CLI::App& app) {
  auto options = std::make_shared<RunOptions>();
  RunOptions& run_options = *options;
  auto* run = app.add_subcommand(
      "run", "run episodes through the navigation tree; each finished episode is appended to DIR/results.jsonl "
             "(rerunning resumes); an episode that fails with an error gets a row with status error and the run goes "
             "on, then exits 2 saying how many failed");
  addConfigOptions(*run, run_options.config);
  run->add_option("--episodes", run_options.episodes,
                  "R2R-CE episode file (default: generate run.episodes on sim.scene); scene_ids resolve under "
                  "sim.scenes_dir when set");
  run->add_option("--episode-ids", run_options.episode_ids,
                  "run only these episodes: one id per line (# comments) or a JSON list (default: all)");
  run->add_option("--safety", run_options.safety,
                  "off | check | repair | oracle (overrides safety.mode; oracle: the upper bound, the scene mesh's "
                  "judge as validator, simulator only)");
  run->add_option("--out", run_options.out, "output folder")->capture_default_str();
  run->add_option("--shard", run_options.shard,
                  "i/N: run shard i of N (0 <= i < N). With at least N scenes a shard takes whole scenes (largest "
                  "first, each to the shard with fewest episodes; ties by scene id), so each scene is loaded by one "
                  "shard; with fewer scenes, every N-th episode of the scene-grouped order starting at i")
      ->check([](const std::string& value) {
        return value.empty() ? std::string("--shard = \"\": expected i/N") : std::string();
      });
  run->add_flag("--dry-run", run_options.dry_run,
                "print the estimate of model calls, tokens and cost (JSON) and exit 0 without running or writing");
  run->add_option("--capture-failures", run_options.capture_failures,
                  "write a regression case into DIR for every decision where a raw proposal truly collided, the "
                  "validator missed or a repair failed, and every executed move that collided (aonav regress DIR)");
  run->add_flag("--resume-other-build", run_options.resume_other_build,
                "accept result rows made by another aonav build (or before builds were recorded, or with no "
                "config.yaml to compare them with) when resuming --out; said on stderr. Without it such a resume is "
                "refused (exit 2) naming both builds");
  return [options]() { return runRun(*options); };
}

Runner addCompareCommand(CLI::App& app) {
  auto options = std::make_shared<CompareOptions>();
  CompareOptions& compare_options = *options;
  auto* compare = app.add_subcommand(
      "compare", "run the same episodes under each safety arm and compare them side by side (summary.json, "
                 "summary.md, results.csv, pictures as PNG and SVG; a JSON answer on stdout)");
  addConfigOptions(*compare, compare_options.config);
  compare->add_option("--arms", compare_options.arms,
                      "comma-separated arms of off, check, repair, oracle (oracle: the upper bound, simulator only)")
      ->capture_default_str();
  compare->add_option("--episodes", compare_options.episodes,
                      "R2R-CE episode file (default: generated); scene_ids resolve under sim.scenes_dir when set");
  compare->add_option("--episode-ids", compare_options.episode_ids,
                      "compare only these episodes: one id per line (# comments) or a JSON list (default: all)");
  compare->add_option("--out", compare_options.out, "output folder")->capture_default_str();
  compare->add_flag("--dry-run", compare_options.dry_run,
                    "print the estimate of model calls, tokens and cost of every arm (JSON) and exit 0 without running");
  compare->add_flag("--resume-other-build", compare_options.resume_other_build,
                    "accept result rows made by another aonav build in the arms' folders (as aonav run "
                    "--resume-other-build); said on stderr. Without it such a resume is refused (exit 2) before any "
                    "arm runs");
  return [options]() { return runCompare(*options); };
}

Runner addSafetyCostCommand(CLI::App& app) {
  auto options = std::make_shared<evaluation::SafetyCostOptions>();
  evaluation::SafetyCostOptions& o = *options;
  o.jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  auto* cost = app.add_subcommand(
      "safety-cost",
      "the safety-cost benchmark (issue 23): every arm on the same generated episodes of --apartments apartments "
      "(and --home), each (scene, arm) a child 'aonav run' in OUT/scenes/NAME/ARM (log beside it), --jobs at once, "
      "longest first; then OUT/summary.{json,md}: pooled and per-scene SR, OSR, SPL, NE, nDTW, collisions, mesh "
      "contacts, false alarms by reason, misses, empty choices, paired bootstrap differences and the issue's targets. "
      "Rerunning resumes. Progress on stderr, one JSON answer on stdout; exit 2 at the end when a unit failed");
  cost->footer(
      "Every unit runs the demo's proposers (heuristic low level with its error model, llm.high.provider=oracle) "
      "with run.seed = K for builtin:K (--home-seed for --home); --set overrides them. The oracle arm is the upper "
      "bound (the scene mesh's exact judge as validator: simulator only), never a safety-layer result. Sizing "
      "(measured, 2 cores): see apps/README.md.");
  addConfigOptions(*cost, o.config_file, o.sets);
  cost->add_option("--out", o.out, "output folder")->capture_default_str();
  cost->add_option("--apartments", o.apartments, "generated apartments builtin:K (1 to 1000)")->capture_default_str();
  cost->add_option("--first-apartment", o.first_apartment, "K of the first apartment; the others follow")
      ->capture_default_str();
  cost->add_option("--episodes-per-scene", o.episodes_per_scene, "generated episodes per apartment")
      ->capture_default_str();
  cost->add_option("--home", o.home,
                   "FILE: one more scene, a mesh (e.g. DATA/omplapp/Home_env.dae, OMPL's Home world; DATA is the "
                   "shared data folder); default none");
  cost->add_option("--home-scale", o.home_scale, "--home's units to metres (0.0254: inches)")->capture_default_str();
  cost->add_option("--home-episodes", o.home_episodes, "generated episodes in --home")->capture_default_str();
  cost->add_option("--home-seed", o.home_seed, "run.seed of --home's episodes")->capture_default_str();
  cost->add_option("--min-geodesic", o.min_geodesic,
                   "run.min_geodesic of the generated episodes (m; 6 = twice the goal radius, so no goal is in reach "
                   "from the route's first half)")
      ->capture_default_str();
  cost->add_option("--arms", o.arms, "comma-separated arms of off, check, repair, oracle")->capture_default_str();
  cost->add_option("--jobs", o.jobs, "units run at once (default: the hardware threads)")->capture_default_str();
  cost->add_flag("--dry-run", o.dry_run,
                 "print the plan (scenes, episodes, arms, every unit's command) as JSON and exit 0; nothing written");
  cost->add_flag("--report-only", o.report_only,
                 "only re-aggregate OUT (its plan.json, run.json and results) into summary.{json,md}; other options "
                 "are not used");
  cost->add_flag("--resume-other-build", o.resume_other_build,
                 "resume units whose rows another aonav build made (passed to every unit's aonav run); said on stderr");
  return [options]() { return runSafetyCost(*options); };
}

Runner addMergeCommand(CLI::App& app) {
  auto options = std::make_shared<MergeOptions>();
  MergeOptions& merge_options = *options;
  auto* merge = app.add_subcommand("merge", "join the results.jsonl of several run folders (shards), with their decisions.jsonl and VLN-CE predictions");
  merge->add_option("dirs", merge_options.inputs, "run folders")->required();
  merge->add_option("--out", merge_options.out, "output folder")->required();
  merge->add_flag("--resume-other-build", merge_options.resume_other_build,
                  "join shards whose rows different aonav builds made (each row keeps its setup); said on stderr. "
                  "Without it such a merge is refused (exit 2), as are shards that ran one arm with different "
                  "configurations");
  return [options]() { return runMerge(*options); };
}

Runner addRegressCommand(CLI::App& app) {
  auto options = std::make_shared<RegressOptions>();
  RegressOptions& regress_options = *options;
  auto* regress = app.add_subcommand(
      "regress", "run collision regression cases (folders with case.yaml, proposals.json, expect.yaml), print a "
                 "table, write a JSON report; exit 1 on any regression (format: tests/regression/README.md)");
  regress->add_option("paths", regress_options.paths, "case folders, or folders holding cases (searched recursively)")
      ->required();
  regress->add_flag("--update", regress_options.update,
                    "rewrite each case's expect.yaml from the current behaviour (safety rules still apply)");
  regress->add_option("--report", regress_options.report, "JSON report file")->capture_default_str();
  regress->add_option("--tag", regress_options.tags, "run only cases with this tag (repeatable)");
  return [options]() { return runRegress(*options); };
}

Runner addCorpusCommand(CLI::App& app) {
  auto options = std::make_shared<CorpusOptions>();
  CorpusOptions& corpus_options = *options;
  auto* corpus = app.add_subcommand(
      "corpus", "write the starting corpus of generated regression cases (38 small rooms, 10 hazard categories)");
  corpus->add_option("--out", corpus_options.out, "output folder (existing cases are not overwritten)")->required();
  corpus->add_option("--view-size", corpus_options.view_size, "views rendered to build each map (px)")
      ->capture_default_str()
      ->check(CLI::Range(32, 1024));
  return [options]() { return runCorpus(*options); };
}

Runner addTreeCommand(CLI::App& app) {
  auto options = std::make_shared<TreeOptions>();
  TreeOptions& tree_options = *options;
  auto* tree = app.add_subcommand(
      "tree", "behaviour trees for Groot2 and Nav2 users: --models writes the <TreeNodesModel> of every registered "
              "node (BehaviorTree.CPP v4 XML) on stdout; --validate FILE checks a tree and prints every problem with "
              "its line (JSON), exit 2 when there is one");
  tree->add_flag("--models", tree_options.models, "write the node models (ports, types, defaults, descriptions)");
  tree->add_flag("--validate", tree_options.validate, "check the tree FILE against the registered nodes");
  tree->add_option("file", tree_options.file, "the tree file of --validate");
  tree->add_option("--dialect", tree_options.dialect,
                   "aonav | nav2: accept Nav2's control and decorator nodes and list, by name, the action and "
                   "condition nodes aonav does not implement (not problems: exit 0 when nothing else is wrong); "
                   "a BehaviorTree.CPP v3 file (Nav2 Humble, Iron: no BTCPP_format) is read with BT.CPP's v3 to "
                   "v4 rules, a warning for each")
      ->capture_default_str();
  // The node bound executive.max_tree_nodes, as `run` applies it.
  addConfigOptions(*tree, tree_options.config);
  return [options]() { return runTreeCommand(*options); };
}

Runner addPseudolabelsCommand(CLI::App& app) {
  auto options = std::make_shared<distill::PseudolabelsOptions>();
  distill::PseudolabelsOptions& labels_options = *options;
  auto* labels = app.add_subcommand(
      "pseudolabels",
      "waypoint distillation (issue 16): sample navigable locations, run the low-level proposer on their views, "
      "validate and repair every waypoint, append one record per location to OUT/labels.jsonl "
      "(OUT/scenes/REL/labels.jsonl with --scenes-dir; rerunning resumes), "
      "export ETPNav's 120x12 heatmaps (.npy + index.json) and navmesh reference labels; or --evaluate LABELS "
      "--reference REF: Chamfer, Hausdorff and mesh-checked reachability, raw vs safety-checked");
  addConfigOptions(*labels, labels_options.config_file, labels_options.sets);
  labels->add_option("--scene", labels_options.scene, "FILE | builtin:K (sets sim.scene; sim.scale and sim.up apply)");
  labels->add_option_function<std::string>(
      "--scenes-dir",
      [&labels_options](const std::string& v) {
        labels_options.scenes_dir = v;
        labels_options.scenes_dir_given = true;
      },
      "DIR: label every scene mesh under DIR (.glb .gltf .ply .obj .dae .off at any depth, folder links followed, "
      "names with \"semantic\" left out), --locations each, into OUT/scenes/REL/, one export in OUT/export; "
      "Habitat dataset ids (mp3d/, hm3d/, gibson/) load y up under sim.up auto; a scene that fails is named and "
      "the others go on (exit 2 at the end)");
  labels->add_option("--locations", labels_options.locations, "locations to label per scene (points x headings)")
      ->capture_default_str();
  labels->add_option("--seed", labels_options.seed, "seed of the location sampling")->capture_default_str();
  labels->add_option("--min-spacing", labels_options.min_spacing, "least distance between two points (m)")
      ->capture_default_str();
  labels->add_option("--headings", labels_options.headings, "agent headings per point, evenly spaced")
      ->capture_default_str();
  labels->add_option("--instruction", labels_options.instruction, "the instruction the low-level prompt gets")
      ->capture_default_str();
  labels->add_option("--out", labels_options.out, "output folder")->capture_default_str();
  labels->add_option("--shard", labels_options.shard,
                     "i/N (0 <= i < N): with at least N scenes (--scenes-dir) whole scenes per shard, as aonav run "
                     "deals episodes; else (one scene, or fewer scenes than shards) locations dealt round-robin: one "
                     "scene's i, i + N, i + 2N, ...");
  labels->add_flag("--dry-run", labels_options.dry_run,
                   "print the estimate of model calls, tokens and cost (JSON) and exit 0 without labelling");
  labels->add_flag("--export-only", labels_options.export_only, "re-export DIR's records without labelling");
  labels->add_flag("--resume-other-build", labels_options.resume_other_build,
                   "add labels to a --out whose labels another aonav build made (OUT/builds.json); said on stderr. "
                   "Without it such a rerun is refused (exit 2) naming both builds");
  labels->add_option("--views", labels_options.views,
                     "0 | 12: also export the 12 RGB-D views at 30 degree steps per location (ETPNav's input)")
      ->capture_default_str();
  labels->add_option("--evaluate", labels_options.evaluate,
                     "LABELS: a labels.jsonl or its folder (a --scenes-dir folder: all its scenes) to evaluate");
  labels->add_option("--reference", labels_options.reference,
                     "REF: export/reference.jsonl (navmesh reference labels) or another label file");
  return [options]() { return runPseudolabels(*options); };
}

Runner addConfigCommand(CLI::App& app) {
  struct Config {
    ConfigOptions options;
    bool print = false;  // required: --print is the only action
  };
  auto state = std::make_shared<Config>();
  ConfigOptions& config_options = state->options;
  bool& print_config = state->print;
  auto* config = app.add_subcommand("config", "show the effective configuration");
  addConfigOptions(*config, config_options);
  config->add_flag("--print", print_config, "print it as YAML")->required();
  return [state]() { return runConfigPrint(state->options); };
}

}  // namespace aonav::apps
