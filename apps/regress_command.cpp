// SPDX-License-Identifier: Apache-2.0
#include "regress_command.hpp"

#include <algorithm>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <set>
#include <sstream>
#include <system_error>

#include <nlohmann/json.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/regression.hpp"
#include "aonav/evaluation/regression_corpus.hpp"
#include "commands.hpp"

namespace aonav::apps {

using nlohmann::json;

namespace {

json toJson(const evaluation::CaseResult& r, const evaluation::RegressionCase* c) {
  json j = {{"name", r.name}, {"directory", r.directory}, {"status", r.status}, {"seconds", r.seconds}};
  if (c != nullptr) j["tags"] = c->tags;
  if (!r.error.empty()) j["error"] = r.error;
  j["proposals"] = json::array();
  for (const auto& p : r.proposals) {
    json q = {{"id", p.id},
              {"verdict", p.verdict},
              {"first_failing_segment", p.first_failing_segment < 0 ? json() : json(p.first_failing_segment)},
              {"repair", p.repair},
              {"added_length_m", p.added_length_m},
              {"failures", p.failures},
              {"improvements", p.improvements},
              {"allowed_by_policy", p.policy_notes}};
    if (!p.repair_outcome.empty()) q["repair_outcome"] = p.repair_outcome;
    auto points = [](const Path3& path) {
      json a = json::array();
      for (const auto& v : path) a.push_back({v.x(), v.y(), v.z()});
      return a;
    };
    q["raw"] = points(p.raw);
    q["followed"] = points(p.followed);
    if (p.raw_truly_collides) q["raw_truly_collides"] = *p.raw_truly_collides;
    if (p.followed_truly_collides) q["followed_truly_collides"] = *p.followed_truly_collides;
    if (p.raw_truly_unsupported) q["raw_truly_unsupported"] = *p.raw_truly_unsupported;
    if (p.followed_truly_unsupported) q["followed_truly_unsupported"] = *p.followed_truly_unsupported;
    j["proposals"].push_back(q);
  }
  return j;
}

// The case folders (holding case.yaml) at or under `paths`, as evaluation::findCases finds them, but
// walked without a throwing call: symbolic links to folders are not followed (no loop can be
// entered), and a link that loops or dangles, or a folder that cannot be listed, is named in an
// InvalidArgument instead of escaping as a filesystem_error. A case.yaml that cannot be judged
// (a looping link) still counts as a case, so that reading it reports an error for it.
std::vector<std::string> findCaseFolders(const std::vector<std::string>& paths) {
  namespace fs = std::filesystem;
  std::set<std::string> found;
  for (const std::string& path : paths) {
    std::error_code error;
    const fs::file_status status = fs::status(path, error);
    if (!fs::exists(status)) {
      throwInvalid("case path", shortPrefix(path), error ? error.message() : std::string("does not exist"));
    }
    const size_t before = found.size();
    std::error_code case_error;
    if (fs::is_directory(status) && fs::exists(fs::symlink_status(fs::path(path) / "case.yaml", case_error))) {
      found.insert(fs::path(path).lexically_normal().string());
    } else if (fs::is_directory(status)) {
      fs::recursive_directory_iterator it(path, fs::directory_options::none, error);
      for (; !error && it != fs::recursive_directory_iterator(); it.increment(error)) {
        if (it->path().filename() != "case.yaml") continue;
        std::error_code entry_error;
        const fs::file_status entry = it->symlink_status(entry_error);
        if (!entry_error && !fs::is_directory(entry)) found.insert(it->path().parent_path().lexically_normal().string());
      }
      if (error) throwInvalid("case path", shortPrefix(path), "cannot be searched: " + error.message());
    }
    if (found.size() == before) throwInvalid("case path", shortPrefix(path), "holds no case (no case.yaml)");
  }
  return {found.begin(), found.end()};
}

}  // namespace

int runRegress(const RegressOptions& options) {
  const std::vector<std::string> dirs = findCaseFolders(options.paths);
  json report = {{"cases", json::array()}};
  std::map<std::string, int> counts;
  std::cout << std::left << std::setw(34) << "case" << std::setw(20) << "tags" << std::setw(10) << "proposals"
            << std::setw(10) << "flagged" << std::setw(10) << "repaired" << std::setw(8) << "truth" << std::setw(8)
            << "ms" << "status\n";
  std::vector<std::string> details;
  for (const std::string& dir : dirs) {
    std::optional<evaluation::RegressionCase> c;
    evaluation::CaseResult r;
    try {
      c = evaluation::readCase(dir);
    } catch (const std::exception& e) {
      r.name = dir;
      r.directory = dir;
      r.status = "error";
      r.error = e.what();
    }
    if (c && !options.tags.empty() &&
        std::none_of(c->tags.begin(), c->tags.end(), [&](const std::string& t) {
          return std::find(options.tags.begin(), options.tags.end(), t) != options.tags.end();
        })) {
      continue;
    }
    if (c) {
      r = evaluation::runCase(*c);
      if (options.update && r.status != "error") {
        evaluation::updateExpectations(*c, r);
        r = evaluation::runCase(evaluation::readCase(dir));  // judged again against what was written
        r.status = r.status == "pass" ? "updated" : r.status;
      }
    }
    int flagged = 0, repaired = 0, colliding = 0, judged = 0;
    for (const auto& p : r.proposals) {
      flagged += p.verdict != "free";
      repaired += p.repair == "repaired";
      if (p.raw_truly_collides) {
        ++judged;
        colliding += *p.raw_truly_collides;
      }
    }
    std::string tags;
    if (c) {
      for (const auto& t : c->tags) tags += (tags.empty() ? "" : ",") + t;
    }
    std::ostringstream truth;
    if (judged > 0) {
      truth << colliding << "/" << judged;
    } else {
      truth << "-";
    }
    std::cout << std::left << std::setw(34) << r.name.substr(0, 33) << std::setw(20) << tags.substr(0, 19)
              << std::setw(10) << r.proposals.size() << std::setw(10) << flagged << std::setw(10) << repaired
              << std::setw(8) << truth.str() << std::setw(8) << std::llround(r.seconds * 1000) << r.status << "\n";
    if (!r.error.empty()) details.push_back(r.name + ": " + r.error);
    for (const auto& p : r.proposals) {
      for (const auto& f : p.failures) details.push_back(r.name + " proposal " + std::to_string(p.id) + ": " + f);
      for (const auto& f : p.improvements) details.push_back(r.name + " proposal " + std::to_string(p.id) + " (better): " + f);
      for (const auto& f : p.policy_notes) details.push_back(r.name + " proposal " + std::to_string(p.id) + " (policy): " + f);
    }
    if (r.status == "new") details.push_back(r.name + ": no expect.yaml yet; review it with aonav regress --update");
    ++counts[r.status];
    report["cases"].push_back(toJson(r, c ? &*c : nullptr));
  }
  std::cout << "(flagged: proposals the validator did not pass; repaired: repairs that succeeded; truth: "
               "proposals that truly collide with the scene mesh / proposals judged)\n";
  for (const auto& d : details) std::cout << "  " << d << "\n";
  const int bad = counts["fail"] + counts["error"] + counts["new"];
  std::cout << "\n" << report["cases"].size() << " cases: ";
  bool first = true;
  for (const auto& [status, n] : counts) {
    std::cout << (first ? "" : ", ") << n << " " << status;
    first = false;
  }
  std::cout << "\nreport: " << options.report << "\n";
  report["summary"] = counts;
  report["regressions"] = bad;
  if (!options.report.empty()) writeTextFileAtomic(options.report, report.dump(1) + "\n");
  return bad > 0 ? 1 : 0;
}

int runCorpus(const CorpusOptions& options) {
  requireOutputDirectory(options.out, "--out");
  evaluation::CorpusParams params;
  params.view_size = options.view_size;
  const evaluation::CorpusReport report = evaluation::generateCorpus(options.out, params);
  std::cout << "wrote " << report.cases.size() << " cases under " << options.out << "\n";
  for (const auto& p : report.problems) std::cout << "  problem: " << p << "\n";
  std::cout << "run them: aonav regress " << options.out << "\n";
  return report.problems.empty() ? 0 : 1;
}

}  // namespace aonav::apps
