// SPDX-License-Identifier: Apache-2.0
// The executive's entry points: validator_params_for and run_episode (a whole episode, as aonav run).
#include <memory>

#include <pybind11/stl.h>

#include "aonav/common/observation.hpp"
#include "aonav/evaluation/simulated_episode.hpp"
#include "aonav/executive/navigation.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "bindings.hpp"
#include "config.hpp"

namespace aonav::python {

using namespace pybind11::literals;  // NOLINT(google-build-using-namespace)

void bindRunEpisode(py::module_& m) {
  m.def(
      "validator_params_for",
      [](const planning::ValidatorParams& params, const std::shared_ptr<Observation>& observation) {
        if (!observation) throw py::value_error("observation: None");
        return executive::validatorParamsFor(params, *observation);
      },
      "params"_a, "observation"_a,
      "The validator's parameters for the map an observation built: its viewpoint (the agent's pose), camera "
      "height and field of view, and with floor cameras (Observation.map_views) camera_steepest_deg, as the "
      "executive's ProposalStep takes them; ValueError when a floor-camera observation's camera does not stand "
      "at the cameras' centre.");

  m.def(
      "run_episode",
      [](const sim::Episode& episode, const std::shared_ptr<sim::Scene>& scene, const Config& config) {
        if (!scene) throw py::value_error("scene: None");
        evaluation::EpisodeOutcome outcome;
        {
          py::gil_scoped_release release;
          outcome = evaluation::runEpisode(episode, scene, config.config, environmentVariable, "");
        }
        const auto& s = outcome.stats;
        py::dict stats("decisions"_a = s.decisions, "candidates"_a = s.candidates,
                       "usable_candidates"_a = s.usable_candidates, "repairs"_a = s.repairs,
                       "guarded_steps"_a = s.guarded_steps, "guard_stops"_a = s.guard_stops,
                       "provisional_horizons"_a = s.provisional_horizons,
                       "contact_collisions"_a = py::none(),  // no mesh judge runs here: not measured, never 0
                       "recoveries"_a = s.recoveries, "give_ups"_a = s.give_ups);
        return py::dict("episode_id"_a = outcome.episode.episode_id, "metrics"_a = metricsToDict(outcome.metrics),
                        "stats"_a = stats,
                        "trajectory"_a = outcome.trajectory, "tree_status"_a = outcome.tree_status,
                        "seconds"_a = outcome.seconds);
      },
      "episode"_a, "scene"_a, "config"_a,
      "Runs one whole episode with the configured behaviour tree and providers (as `aonav run`), without the GIL.");
}

}  // namespace aonav::python
