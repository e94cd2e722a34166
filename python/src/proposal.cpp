// SPDX-License-Identifier: Apache-2.0
// ProposalStep (with aonav's providers or with answers from Python), its StepProposal and candidates.
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <pybind11/stl.h>

#include "aonav/common/errors.hpp"
#include "aonav/evaluation/simulated_episode.hpp"
#include "aonav/executive/components.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/llm/llm_client.hpp"
#include "aonav/llm/proposers.hpp"
#include "bindings.hpp"
#include "config.hpp"
#include "map.hpp"
#include "repair.hpp"
#include "validation.hpp"

namespace aonav::python {

using namespace pybind11::literals;  // NOLINT(google-build-using-namespace)

namespace {

/// An LlmClient whose answers come from a Python callable: `answer(requests) -> list[str]`, each
/// request a dict {system, user, images (PNG bytes), tag}. The user keeps their own model client;
/// aonav renders the prompts and parses the answers. A callable that raises, or returns something
/// other than one string per request, gives every request of the batch an Error (never an answer),
/// so the step fails closed.
class PythonLlmClient final : public llm::LlmClient {
 public:
  PythonLlmClient(py::object answer, std::string identity) : answer_(std::move(answer)), identity_(std::move(identity)) {}
  ~PythonLlmClient() override {
    py::gil_scoped_acquire gil;
    answer_ = py::object();
  }

  std::vector<Expected<llm::LlmResponse>> completeAll(const std::vector<llm::LlmRequest>& requests) override {
    std::vector<Expected<llm::LlmResponse>> out;
    const auto t0 = std::chrono::steady_clock::now();
    py::gil_scoped_acquire gil;
    try {
      py::list batch;
      for (const auto& r : requests) {
        py::list images;
        for (const auto& png : r.images) images.append(py::bytes(png));
        batch.append(py::dict("system"_a = r.system, "user"_a = r.user, "images"_a = images, "tag"_a = r.tag));
      }
      const py::object answers = answer_(batch);
      const auto texts = answers.cast<std::vector<std::string>>();
      if (texts.size() != requests.size()) {
        throw std::runtime_error("returned " + std::to_string(texts.size()) + " answers for " +
                                 std::to_string(requests.size()) + " requests");
      }
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      for (const auto& text : texts) {
        if (text.empty()) {
          out.emplace_back(Error{"empty_answer", "the Python answer was empty"});
          continue;
        }
        llm::LlmResponse response;
        response.text = text;
        response.latency_s = seconds;
        out.emplace_back(std::move(response));
      }
    } catch (const std::exception& e) {
      out.clear();
      for (size_t i = 0; i < requests.size(); ++i) {
        out.emplace_back(Error{"python_error", std::string("the Python answer callable failed: ") + e.what()});
      }
    }
    return out;
  }
  std::string describe() const override { return identity_; }

 private:
  py::object answer_;
  std::string identity_;
};

/// A ProposalStep with the parts it borrows.
struct ProposalStepHolder {
  executive::AonavConfig config;
  executive::Components parts;
  std::unique_ptr<llm::LlmClient> python_low;
  std::unique_ptr<llm::LlmClient> python_high;
  std::unique_ptr<llm::LowLevelProposer> low;
  std::unique_ptr<llm::PathAgent> high;
  std::shared_ptr<sim::Scene> scene;
  /// The evidence copy taken with the map's snapshot for the current run (the step's validators).
  std::shared_ptr<std::shared_ptr<const SubVoxelEvidence>> evidence = std::make_shared<std::shared_ptr<const SubVoxelEvidence>>();
  std::unique_ptr<executive::ProposalStep> step;
};

py::dict candidateToDict(const executive::ProposalCandidate& c) {
  return py::dict("id"_a = c.id, "view"_a = viewName(c.view), "markers"_a = c.markers,
                  "raw"_a = pathToNumpy(c.raw), "raw_verdict"_a = verdictToDict(c.raw_verdict),
                  "repair"_a = repairToDict(c.repair), "path"_a = pathToNumpy(c.path), "usable"_a = c.usable,
                  "safety"_a = c.safety, "provisional"_a = c.provisional, "proven_prefix_m"_a = c.proven_prefix_m,
                  "error"_a = c.error.empty() ? py::object(py::none()) : py::object(py::str(c.error)));
}

// ProposalStep(config, low_answer, high_answer, scene, goal, safety).
std::unique_ptr<ProposalStepHolder> makeProposalStep(const Config& config, const py::object& low_answer,
                                                     const py::object& high_answer,
                                                     const std::shared_ptr<sim::Scene>& scene, const py::object& goal,
                                                     const py::object& safety) {
  auto h = std::make_unique<ProposalStepHolder>();
  h->config = config.config;
  if (!safety.is_none()) h->config.safety = executive::parseSafetyMode(safety.cast<std::string>());
  h->scene = scene;
  std::optional<Eigen::Vector3d> g;
  if (!goal.is_none()) g = vector3FromPython(goal, "goal");
  // Providers replaced by Python callables are not built (no API key needed for them).
  executive::AonavConfig built = h->config;
  if (!low_answer.is_none()) built.low.provider = "heuristic";
  if (!high_answer.is_none()) built.high.provider = "heuristic";
  h->parts = evaluation::makeComponents(built, environmentVariable, scene.get(), g);
  llm::LowLevelProposer* low = h->parts.low.get();
  llm::PathAgent* high = h->parts.high.get();
  if (!low_answer.is_none()) {
    h->python_low = std::make_unique<PythonLlmClient>(low_answer, "python:low");
    llm::LlmProposerParams p;
    p.max_waypoints = h->config.proposer.max_waypoints;
    h->low = std::make_unique<llm::LlmLowLevelProposer>(*h->python_low, h->config.prompts, p);
    low = h->low.get();
  }
  if (!high_answer.is_none()) {
    h->python_high = std::make_unique<PythonLlmClient>(high_answer, "python:high");
    h->high = std::make_unique<llm::LlmPathAgent>(*h->python_high, h->config.prompts);
    high = h->high.get();
  }
  if (h->config.safety == executive::SafetyMode::kOracle) {
    throw py::value_error("safety = oracle: the oracle arm (the scene mesh's judge as validator, an upper "
                          "bound) runs only in aonav run / compare; use off, check or repair");
  }
  // The map's validator with the evidence copied with the map for each run.
  auto evidence = h->evidence;
  executive::ValidatorFactory validators = [evidence](std::shared_ptr<const octomap::OcTree> map,
                                                      const planning::ValidatorParams& params) {
    return std::unique_ptr<planning::PathValidator>(
        std::make_unique<planning::OctreePathValidator>(std::move(map), params, *evidence));
  };
  h->step = std::make_unique<executive::ProposalStep>(*h->parts.segmenter, h->config.markers, *low, *high,
                                                      h->config.validator, h->config.repair,
                                                      h->config.safety, h->config.low.http.retry.step_deadline_s,
                                                      validators, h->config.provisional);
  return h;
}

}  // namespace

void bindProposals(py::module_& m) {
  py::class_<executive::ProposalCandidate>(m, "ProposalCandidate", "One candidate path of a step, raw and after the safety layer.")
      .def_readonly("id", &executive::ProposalCandidate::id)
      .def_property_readonly("view", [](const executive::ProposalCandidate& c) { return viewName(c.view); })
      .def_readonly("markers", &executive::ProposalCandidate::markers)
      .def_property_readonly("raw", [](const executive::ProposalCandidate& c) { return pathToNumpy(c.raw); })
      .def_readonly("raw_verdict", &executive::ProposalCandidate::raw_verdict)
      .def_readonly("repair", &executive::ProposalCandidate::repair)
      .def_property_readonly("path", [](const executive::ProposalCandidate& c) { return pathToNumpy(c.path); },
                             "what the robot would follow under the safety mode (N x 3)")
      .def_readonly("usable", &executive::ProposalCandidate::usable)
      .def_readonly("safety", &executive::ProposalCandidate::safety)
      .def_readonly("provisional", &executive::ProposalCandidate::provisional)
      .def_readonly("proven_prefix_m", &executive::ProposalCandidate::proven_prefix_m)
      .def_readonly("error", &executive::ProposalCandidate::error)
      .def("to_dict", &candidateToDict);

  py::class_<executive::StepProposal, std::shared_ptr<executive::StepProposal>>(m, "StepProposal",
                                                                                "What one AO-Planner decision produced.")
      .def_readonly("candidates", &executive::StepProposal::candidates)
      .def_readonly("validator", &executive::StepProposal::validator,
                    "the ValidatorParams of this step: policy, the cameras' viewpoint and their geometry")
      .def_property_readonly("chosen", [](const executive::StepProposal& s) -> py::object {
        const auto* c = s.chosen();
        if (c == nullptr) return py::none();
        return py::cast(*c);
      }, "the chosen candidate, or None (STOP or no safe candidate)")
      .def_property_readonly("choice", [](const executive::StepProposal& s) {
        return py::dict("candidate"_a = s.choice.candidate, "thought"_a = s.choice.thought, "notes"_a = s.choice.notes,
                        "stop"_a = s.choice.candidate == -1,
                        "no_safe_candidate"_a = s.choice.candidate == llm::kNoSafeCandidate);
      }, "candidate id (-1 STOP, -2 no safe candidate: recover), thought and notes")
      .def_property_readonly("views", [](const std::shared_ptr<executive::StepProposal>& s) {
        py::list views;
        for (const auto& v : s->views) {
          py::dict d("view"_a = viewName(v.view), "markers"_a = v.markers.markers.size() > 0 ? v.markers.markers.size() - 1 : 0,
                     "skipped"_a = v.markers.skipped, "skip_reason"_a = v.markers.skip_reason,
                     "segmenter_error"_a = v.segmenter_error, "low_ok"_a = static_cast<bool>(v.low.answer),
                     "raw_text"_a = v.low.raw_text);
          if (!v.low.answer) d["low_error"] = v.low.answer.error().code + ": " + v.low.answer.error().message;
          d["mask"] = v.mask.empty() ? py::object(py::none()) : py::object(imageView(v.mask, s));
          d["annotated"] = v.annotated.empty() ? py::object(py::none()) : py::object(imageView(v.annotated, s));
          d["candidates_image"] =
              v.candidates_image.empty() ? py::object(py::none()) : py::object(imageView(v.candidates_image, s));
          views.append(d);
        }
        return views;
      }, "per view: markers, ground mask and annotated images (read-only views), the low-level answer")
      .def_readonly("seconds", &executive::StepProposal::seconds)
      .def_readonly("llm_seconds", &executive::StepProposal::llm_seconds)
      .def_readonly("llm_errors", &executive::StepProposal::llm_errors)
      .def_readonly("llm_failed", &executive::StepProposal::llm_failed)
      .def_property_readonly("policy", [](const executive::StepProposal& s) { return planning::describePolicy(s.validator); });
}

void bindProposalStep(py::module_& m) {
  py::class_<ProposalStepHolder>(
      m, "ProposalStep",
      "One AO-Planner decision with the safety layer: ground masks, markers, low-level proposals, unprojection, "
      "validation, repair, the PathAgent's choice. The models are the configured providers (llm.low.provider, "
      "llm.high.provider: heuristic, oracle, openai, gemini, replay) unless `low_answer` / `high_answer` are given: "
      "callables taking a list of request dicts {system, user, images (PNG bytes), tag} and returning one answer "
      "text per request, so you keep your own model client while aonav renders the prompts and parses the answers. "
      "run() releases the GIL (the callables take it back).")
      .def(py::init(&makeProposalStep),
           "config"_a, "low_answer"_a = py::none(), "high_answer"_a = py::none(), "scene"_a = py::none(),
           "goal"_a = py::none(), "safety"_a = py::none(),
           "scene: for the semantic segmenter and the oracle PathAgent; goal: the oracle's target (m, W); safety: off | "
           "check | repair (default: the config's safety.mode).")
      .def(
          "run",
          [](ProposalStepHolder& self, const std::shared_ptr<Observation>& observation, const OccupancyMap& map,
             const std::string& instruction, const std::vector<std::string>& history, int decision) {
            if (!observation) throw py::value_error("observation: None");
            auto [snapshot, evidence] = map.snapshotWithEvidence();
            *self.evidence = evidence;
            auto result = std::make_shared<executive::StepProposal>();
            {
              py::gil_scoped_release release;
              *result = self.step->run(*observation, snapshot, instruction, history, decision);
            }
            return result;
          },
          "observation"_a, "map"_a, "instruction"_a, "history"_a = std::vector<std::string>{}, "decision"_a = 0,
          "One decision on `observation` with `map` (already holding the observation's views).")
      .def_property_readonly("safety", [](const ProposalStepHolder& self) { return executive::toString(self.config.safety); });
}

}  // namespace aonav::python
