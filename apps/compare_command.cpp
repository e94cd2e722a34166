// SPDX-License-Identifier: Apache-2.0
#include "compare_command.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/comparison.hpp"
#include "json_output.hpp"

namespace aonav::apps {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::vector<std::string> splitArms(const std::string& text) {
  std::vector<std::string> arms;
  std::stringstream ss(text);
  std::string arm;
  while (std::getline(ss, arm, ',')) {
    if (arm != "off" && arm != "check" && arm != "repair" && arm != "oracle") {
      throwInvalid("--arms", text, "each arm is off, check, repair or oracle");
    }
    // A second run of one arm would write into the same folder and be compared with itself.
    if (std::find(arms.begin(), arms.end(), arm) != arms.end()) throwInvalid("--arms", text, "arm " + arm + " twice");
    arms.push_back(arm);
  }
  if (arms.empty()) throwInvalid("--arms", text, "no arms");
  return arms;
}

evaluation::ComparisonSpec specOf(const CompareOptions& o) {
  return {o.config.file, o.config.sets, o.episodes, o.episode_ids, splitArms(o.arms), o.out, o.resume_other_build};
}

}  // namespace

json compareArms(const CompareOptions& o) {
  const evaluation::ComparisonSpec spec = specOf(o);
  if (o.dry_run) throw InvalidArgument("compare: a dry run has no comparison (runCompare answers it)");
  return evaluation::compareArms(spec, environmentVariable);
}

int runCompare(const CompareOptions& o) {
  if (o.dry_run) {
    std::cout << dumpAnswer(evaluation::comparisonDryRun(specOf(o))) << "\n";
    return 0;
  }
  const json answer = compareArms(o);
  std::cerr << "aonav compare: table in " << answer["files"]["summary_md"].get<std::string>() << ", pictures in "
            << (fs::path(o.out) / "pictures").string() << "\n";
  std::cout << dumpAnswer(answer) << "\n";
  // Episodes that failed with an error were recorded and the comparison went on; the exit says so.
  long failed = 0;
  for (const auto& [arm, s] : answer["summary"]["arms"].items()) failed += s.value("failed_episodes", 0L);
  if (failed > 0) {
    throw InvalidArgument(std::to_string(failed) + " episode(s) of the comparison failed with an error (rows with "
                          "\"status\": \"error\" in " + o.out + "/ARM/results.jsonl; the others ran)");
  }
  return 0;
}

int runDemoCompare(const CompareOptions& o, const std::string& intro) {
  std::cerr << intro << "\n";
  json answer = compareArms(o);
  // The table and the targets are for the person watching (stderr); stdout holds the JSON answer.
  std::cerr << "\n" << readTextFile(answer["files"]["summary_md"].get<std::string>());
  answer["targets"] = printDemoTargets(o.out);
  std::cout << dumpAnswer(answer) << "\n";
  return 0;
}

json printDemoTargets(const std::string& out) {
  std::ifstream in(fs::path(out) / "summary.json");
  const json s = json::parse(in, nullptr, false);
  if (!s.is_object() || !s["arms"].contains("off") || !s["arms"].contains("repair")) return json();
  const json& off = s["arms"]["off"];
  const json& rep = s["arms"]["repair"];
  const double c0 = off["collisions_per_episode"].get<double>();
  const double c1 = rep["collisions_per_episode"].get<double>();
  const double p0 = off["truly_colliding_proposals"].get<double>();
  const long caught = rep.value("validator_caught", 0L), misses = rep.value("validator_misses", 0L);
  const long blind = rep.value("unobserved_misses", 0L), contact = rep.value("contact_collisions", 0L);
  const double sr0 = off["sr"].get<double>(), sr1 = rep["sr"].get<double>();
  const double spl0 = off["spl"].get<double>(), spl1 = rep["spl"].get<double>();
  const double overhead = rep["step_overhead_ms_per_decision"].get<double>();
  const bool fewer_met = c0 > 0 ? c1 <= 0.1 * c0 + 1e-12 : c1 == 0;
  const bool sr_met = sr1 >= sr0 - 1e-9, spl_met = spl1 >= spl0 - 1e-9, overhead_met = overhead <= 50.0;
  auto mark = [](bool ok) { return ok ? "  [met]" : "  [NOT met]"; };
  std::ostringstream fewer;
  fewer << std::fixed << std::setprecision(1) << (c0 > 0 ? 100.0 * (1.0 - c1 / c0) : 0.0) << " % fewer";
  std::cerr << std::fixed << std::setprecision(3) << "\ntargets:\n"
            << "  collisions per episode: off " << c0 << ", repair " << c1 << " -> "
            << (c0 > 0 ? fewer.str() : std::string("off had none")) << " (target >= 90 %)" << mark(fewer_met) << "\n"
            << "  truly colliding raw proposals (off arm, executed unchecked there): " << std::llround(p0) << "\n"
            << "  repair arm: the validator flagged " << caught << " truly colliding proposals, missed " << misses
            << " (target 0)" << mark(misses == 0) << "; " << blind
            << " more passed only through unobserved space the policy allows (the blind region under blind_region)\n"
            << "  repair arm: executed FORWARDs that truly touched the mesh: " << contact << " (target 0)" << mark(contact == 0) << "\n"
            << "  SR: off " << sr0 << ", repair " << sr1 << " (target: not lower)" << mark(sr_met) << "\n"
            << "  SPL: off " << spl0 << ", repair " << spl1 << " (target: not lower)" << mark(spl_met) << "\n"
            << "  step overhead without LLM time: " << overhead << " ms per decision (target <= 50 ms at 256x256;"
            << " the proposal step: masks, markers, unprojection, validation, repair, drawing; map updates are"
            << " measured by aonav bench; on this machine, under whatever else it runs)" << mark(overhead_met) << "\n";
  return {{"collisions_90_percent_fewer", fewer_met},
          {"no_validator_misses", misses == 0},
          {"no_mesh_contact", contact == 0},
          {"sr_not_lower", sr_met},
          {"spl_not_lower", spl_met},
          {"step_overhead_at_most_50_ms", overhead_met}};
}

}  // namespace aonav::apps
