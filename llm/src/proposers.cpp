// SPDX-License-Identifier: Apache-2.0
#include "aonav/llm/proposers.hpp"

#include <algorithm>
#include <limits>
#include <cmath>
#include <map>
#include <random>
#include <sstream>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"

namespace aonav::llm {

void CallAccount::add(const LlmResponse& r) {
  ++calls;
  input_tokens += r.input_tokens;
  output_tokens += r.output_tokens;
  latency_s += r.latency_s;
  if (!r.from_cassette) cost += r.cost;  // a replayed answer is not paid for again
}

void CallAccount::addFailure(const std::string& tag, const Error& error) {
  ++failed_calls;
  errors.push_back((tag.empty() ? std::string() : tag + ": ") + error.message);
}

namespace {

std::set<int> markerIds(const ViewMarkers& markers) {
  std::set<int> ids;
  for (const Marker& m : markers.markers) {
    if (m.id > 0) ids.insert(m.id);
  }
  return ids;
}

std::string joinIds(const std::set<int>& ids) {
  std::string out;
  for (int id : ids) out += (out.empty() ? "" : ", ") + std::to_string(id);
  return out;
}

}  // namespace

LlmLowLevelProposer::LlmLowLevelProposer(LlmClient& client, PromptSet prompts, const LlmProposerParams& params)
    : client_(client), prompts_(std::move(prompts)), params_(params) {
  requireParam(params_.max_waypoints >= 1 && params_.max_waypoints <= 10, "llm.low.max_waypoints",
               params_.max_waypoints, "must be in [1, 10]");
}

std::vector<LowLevelResult> LlmLowLevelProposer::propose(const std::vector<LowLevelQuery>& queries) {
  std::vector<LowLevelResult> results(queries.size());
  std::vector<LlmRequest> requests;
  std::vector<size_t> owners;
  const std::string max_w = std::to_string(params_.max_waypoints);
  for (size_t i = 0; i < queries.size(); ++i) {
    const LowLevelQuery& q = queries[i];
    if (q.markers == nullptr || q.markers->skipped) {
      results[i].answer = Error{"view_skipped", q.markers ? q.markers->skip_reason : "no markers"};
      continue;
    }
    LlmRequest r;
    r.system = renderTemplate(prompts_.low_system, {{"max_waypoints", max_w}});
    r.user = renderTemplate(prompts_.low_user, {{"instruction", q.instruction},
                                                {"view", viewName(q.markers->view)},
                                                {"marker_ids", joinIds(markerIds(*q.markers))},
                                                {"max_waypoints", max_w}});
    r.images = {q.annotated_png};
    r.tag = std::string("low:") + viewName(q.markers->view);
    r.deadline = q.deadline;
    requests.push_back(std::move(r));
    owners.push_back(i);
  }
  auto answers = client_.completeAll(requests);
  std::vector<LlmRequest> again;
  std::vector<size_t> again_owners;
  for (size_t k = 0; k < answers.size(); ++k) {
    LowLevelResult& res = results[owners[k]];
    if (!answers[k]) {
      res.answer = answers[k].error();
      res.account.addFailure(requests[k].tag, answers[k].error());
      continue;
    }
    res.account.add(*answers[k]);
    const std::string& text = answers[k]->text;
    res.raw_text = shortPrefix(text, kMaxStoredAnswerChars);
    res.answer = parseLowLevelAnswer(text, markerIds(*queries[owners[k]].markers), params_.max_waypoints);
    if (!res.answer && params_.retry_once) {
      LlmRequest r = requests[k];
      r.user += "\n\nYour previous answer was:\n" + shortPrefix(text, kMaxQuotedAnswerChars) + "\n\n" +
                renderTemplate(prompts_.retry, {{"error", res.answer.error().message}});
      r.tag += ":retry";
      again.push_back(std::move(r));
      again_owners.push_back(owners[k]);
    }
  }
  if (!again.empty()) {
    auto second = client_.completeAll(again);
    for (size_t k = 0; k < second.size(); ++k) {
      LowLevelResult& res = results[again_owners[k]];
      if (!second[k]) {  // keep the first error
        res.account.addFailure(again[k].tag, second[k].error());
        continue;
      }
      res.account.add(*second[k]);
      res.raw_text = shortPrefix(second[k]->text, kMaxStoredAnswerChars);
      auto parsed = parseLowLevelAnswer(second[k]->text, markerIds(*queries[again_owners[k]].markers), params_.max_waypoints);
      if (parsed) parsed.value().repairs.push_back("answered on the second request");
      res.answer = std::move(parsed);
    }
  }
  return results;
}

void HeuristicProposerParams::validate() const {
  requireParam(max_waypoints >= 1 && max_waypoints <= 10, "proposer.max_waypoints", max_waypoints, "must be in [1, 10]");
  requireParam(corner_cut_rate >= 0 && corner_cut_rate <= 1, "proposer.corner_cut_rate", corner_cut_rate, "must be in [0, 1]");
  requireParam(wall_hug_rate >= 0 && wall_hug_rate <= 1, "proposer.wall_hug_rate", wall_hug_rate, "must be in [0, 1]");
  requireParam(off_floor_rate >= 0 && off_floor_rate <= 1, "proposer.off_floor_rate", off_floor_rate, "must be in [0, 1]");
}

HeuristicLowLevelProposer::HeuristicLowLevelProposer(const HeuristicProposerParams& params) : params_(params) {
  params_.validate();
}

std::vector<LowLevelResult> HeuristicLowLevelProposer::propose(const std::vector<LowLevelQuery>& queries) {
  std::vector<LowLevelResult> results(queries.size());
  ++calls_;
  for (size_t qi = 0; qi < queries.size(); ++qi) {
    const LowLevelQuery& q = queries[qi];
    LowLevelResult& res = results[qi];
    if (q.markers == nullptr || q.markers->skipped || q.view == nullptr) {
      res.answer = Error{"view_skipped", q.markers ? q.markers->skip_reason : "no markers"};
      continue;
    }
    std::mt19937 rng(params_.seed * 7919u + calls_ * 104729u + static_cast<unsigned>(qi) * 31u);
    std::uniform_real_distribution<double> coin(0.0, 1.0);
    const ViewMarkers& vm = *q.markers;
    const int W = q.view->intrinsics.width;
    const int H = q.view->intrinsics.height;
    const double s = std::max(1.0, std::round(50.0 * W / 512.0));
    const Eigen::Vector3d foot = vm.markers.front().p_W;
    // Grid cells of the markers.
    std::map<std::pair<int, int>, int> cell;  // (row, col) -> id
    std::map<int, std::pair<int, int>> where;
    std::vector<int> floor_ids, raised_ids;
    for (const Marker& m : vm.markers) {
      if (m.id == 0) continue;
      const int row = static_cast<int>(std::lround((H - 1 - m.pixel.y()) / s));
      const int col = static_cast<int>(std::lround(m.pixel.x() / s));
      cell[{row, col}] = m.id;
      where[m.id] = {row, col};
      (m.p_W.z() - foot.z() > 0.2 ? raised_ids : floor_ids).push_back(m.id);
    }
    if (floor_ids.empty() && raised_ids.empty()) {
      res.answer = Error{"no_paths", "no markers"};
      continue;
    }
    auto interior = [&](int id) {
      const auto [r, c] = where[id];
      const bool below = r == 1 || cell.count({r - 1, c}) > 0;  // the bottom row has the robot below
      return below && cell.count({r + 1, c}) > 0 && cell.count({r, c - 1}) > 0 && cell.count({r, c + 1}) > 0;
    };
    auto reach = [&](int id) { return (vm.find(id)->p_W - foot).head<2>().norm(); };
    // Columns split in thirds: left, centre, right.
    int max_col = 1;
    for (const auto& [id, rc] : where) max_col = std::max(max_col, rc.second);
    LowLevelAnswer answer;
    std::vector<int> waypoints;
    for (int third = 0; third < 3 && static_cast<int>(waypoints.size()) < params_.max_waypoints; ++third) {
      int best = -1;
      int edge = -1;
      for (int id : floor_ids) {
        const int col = where[id].second;
        const int t = std::min(2, (col - 1) * 3 / std::max(1, max_col));
        if (t != third) continue;
        if (interior(id) && (best < 0 || reach(id) > reach(best))) best = id;
        if (!interior(id) && (edge < 0 || reach(id) > reach(edge))) edge = id;
      }
      const bool hug = edge >= 0 && coin(rng) < params_.wall_hug_rate;
      const int chosen = hug || best < 0 ? edge : best;
      if (chosen < 0) continue;
      if (hug) answer.repairs.push_back("error model: waypoint " + std::to_string(chosen) + " hugs an obstacle");
      waypoints.push_back(chosen);
    }
    if (!raised_ids.empty() && coin(rng) < params_.off_floor_rate) {
      const int raised = raised_ids[static_cast<size_t>(rng() % raised_ids.size())];
      if (waypoints.empty()) {
        waypoints.push_back(raised);
      } else {
        waypoints[static_cast<size_t>(rng() % waypoints.size())] = raised;
      }
      answer.repairs.push_back("error model: marker " + std::to_string(raised) + " off the floor");
    }
    const double centre_col = (W / 2.0) / s;
    for (int w : waypoints) {
      const auto [rw, cw] = where[w];
      std::vector<int> chain;
      for (int row = 1; row < rw; ++row) {
        const double target = centre_col + (cw - centre_col) * (static_cast<double>(row) / rw);
        int pick = -1;
        double gap = 1.6;
        for (const auto& [rc, id] : cell) {
          if (rc.first != row) continue;
          const double g = std::fabs(rc.second - target);
          if (g < gap) {
            gap = g;
            pick = id;
          }
        }
        if (pick > 0) chain.push_back(pick);
      }
      chain.push_back(w);
      if (chain.size() >= 3 && coin(rng) < params_.corner_cut_rate) {
        chain = {chain.front(), w};
        answer.repairs.push_back("error model: path to " + std::to_string(w) + " cuts the corner");
      }
      answer.paths.push_back(chain);
      answer.waypoints.push_back(w);
    }
    if (answer.paths.empty()) {
      res.answer = Error{"no_paths", "no usable marker"};
    } else {
      res.answer = std::move(answer);
    }
  }
  return results;
}

LlmPathAgent::LlmPathAgent(LlmClient& client, PromptSet prompts) : client_(client), prompts_(std::move(prompts)) {
  if (prompts_.high_candidate.empty()) throw InvalidArgument("llm.prompts.high_candidate: the candidate line is empty");
  while (!prompts_.high_candidate.empty() && prompts_.high_candidate.back() == '\n') prompts_.high_candidate.pop_back();
}

namespace {
// One line per candidate from the prompt folder's candidate line: what is said about a candidate
// (its safety tag included) is the prompt's choice, not the code's. Numbered from
// q.first_number (1..k by default), never by id.
std::string describeCandidates(const PathAgentQuery& q, const std::string& line) {
  std::string out;
  for (size_t i = 0; i < q.candidates.size(); ++i) {
    const Candidate& c = q.candidates[i];
    const Eigen::Vector3d end = c.path.empty() ? q.agent.p_WB : c.path.back();
    const Eigen::Vector2d d = (end - q.agent.p_WB).head<2>();
    const double bearing = wrapToPi(std::atan2(d.y(), d.x()) - q.agent.yaw) * 180.0 / kPi;
    std::ostringstream distance;
    distance << std::lround(d.norm() * 10) / 10.0;
    out += renderTemplate(line, {{"id", std::to_string(q.first_number + static_cast<int>(i))},
                                 {"view", viewName(c.view)},
                                 {"distance_m", distance.str()},
                                 {"bearing_deg", std::to_string(std::lround(bearing))},
                                 {"safety", c.safety}}) +
           "\n";
  }
  return out;
}
// What a thought calls a candidate: the number a model is shown (PathAgentQuery::candidates), so
// that the history the executive keeps of it never names an id.
int shownNumber(const PathAgentQuery& q, int id) {
  for (size_t i = 0; i < q.candidates.size(); ++i) {
    if (q.candidates[i].id == id) return q.first_number + static_cast<int>(i);
  }
  return 0;
}
// AO-Planner's label before each image (prompt_manager.py): "(front) Locations {1, 2} in Image 0:",
// the numbers of the candidates drawn on it.
std::vector<std::string> imageLabels(const PathAgentQuery& q) {
  std::vector<std::string> labels;
  for (size_t i = 0; i < q.images.size(); ++i) {
    const std::string image = "Image " + std::to_string(i) + ":";
    if (q.image_views.size() != q.images.size()) {
      labels.push_back(image);
      continue;
    }
    std::string numbers;
    for (size_t k = 0; k < q.candidates.size(); ++k) {
      if (q.candidates[k].view != q.image_views[i]) continue;
      numbers += (numbers.empty() ? "" : ", ") + std::to_string(q.first_number + static_cast<int>(k));
    }
    labels.push_back("(" + std::string(viewName(q.image_views[i])) + ") Locations {" + numbers + "} in " + image);
  }
  return labels;
}
// AO-Planner's "Previous Planning" (zero_shot_agent.py): the last answer's New Planning, with the
// release's texts for the first decision and for an answer without one.
std::string previousPlanning(const std::vector<std::string>& plans) {
  if (plans.empty()) return "Navigation has just started, with no planning yet.";
  return plans.back().empty() ? "No planning in last step." : plans.back();
}
std::string joinHistory(const std::vector<std::string>& history) {
  if (history.empty()) return "nothing yet.";
  std::string out;
  for (size_t i = 0; i < history.size(); ++i) out += (i ? " " : "") + std::to_string(i + 1) + ". " + history[i];
  return out;
}
}  // namespace

PathChoice LlmPathAgent::choose(const PathAgentQuery& q) {
  PathChoice choice;
  if (q.candidates.empty()) {
    choice.candidate = kNoSafeCandidate;
    choice.notes.push_back("no safe candidate: the model is not asked");
    return choice;
  }
  requireParam(q.first_number >= 1, "PathAgentQuery::first_number", q.first_number, "must be >= 1");
  std::set<int> numbers;
  for (size_t i = 0; i < q.candidates.size(); ++i) numbers.insert(q.first_number + static_cast<int>(i));
  LlmRequest r;
  r.system = prompts_.high_system;
  r.user = renderTemplate(prompts_.high_user, {{"instruction", q.instruction},
                                               {"decision", std::to_string(q.decision + 1)},
                                               {"history", joinHistory(q.history)},
                                               {"candidates", describeCandidates(q, prompts_.high_candidate)}});
  r.images = q.images;
  if (prompts_.protocol == Protocol::kAoPlanner) {
    r.user += "\nPrevious Planning: " + previousPlanning(q.plans);
    r.image_labels = imageLabels(q);
    r.image_detail = "low";  // AO-Planner's release (GPT_api.py make_image_content)
  }
  r.tag = "high:" + std::to_string(q.decision);
  r.deadline = q.deadline;
  Expected<HighLevelAnswer> parsed = Error{"no_answer", ""};
  for (int attempt = 0; attempt < 2; ++attempt) {
    const auto answer = client_.complete(r);
    if (!answer) {
      choice.notes.push_back("model call failed: " + answer.error().message);
      choice.account.addFailure(r.tag, answer.error());
      parsed = answer.error();
      break;
    }
    choice.account.add(*answer);
    parsed = parseHighLevelAnswer(answer->text, numbers);
    if (parsed) break;
    r.user += "\n\nYour previous answer was:\n" + shortPrefix(answer->text, kMaxQuotedAnswerChars) + "\n\n" +
              renderTemplate(prompts_.retry, {{"error", parsed.error().message}});
    r.tag += ":retry";
  }
  if (parsed) {
    choice.candidate = parsed->candidate == -1
                           ? -1
                           : q.candidates[static_cast<size_t>(parsed->candidate - q.first_number)].id;
    choice.thought = parsed->thought;
    choice.new_planning = parsed->new_planning;
    return choice;
  }
  if (parsed.error().code == "unknown_candidate") {
    choice.candidate = q.candidates.front().id;
    choice.notes.push_back("unknown candidate number: took the first (AO-Planner's rule)");
  } else {
    choice.candidate = -1;
    choice.notes.push_back("unusable answer (" + parsed.error().message + "): stop (AO-Planner's rule)");
  }
  return choice;
}

OraclePathAgent::OraclePathAgent(GeodesicFunction geodesic, Eigen::Vector3d goal, double stop_distance,
                                 double min_progress)
    : geodesic_(std::move(geodesic)), goal_(std::move(goal)), stop_distance_(stop_distance), min_progress_(min_progress) {}

PathChoice OraclePathAgent::choose(const PathAgentQuery& q) {
  PathChoice choice;
  const double here = geodesic_(q.agent.p_WB, goal_);
  std::ostringstream thought;
  thought << "oracle: " << std::lround(here * 100) / 100.0 << " m to the goal";
  if (here < stop_distance_) {
    thought << ", within " << stop_distance_ << " m: stop";
    choice.thought = thought.str();
    return choice;
  }
  // Among candidates that get at least min_progress closer, the one leaving the least distance to
  // the goal, charged for its length beyond the straight line (a detour costs path length, and SPL).
  double best = here;
  double best_score = std::numeric_limits<double>::infinity();
  for (const Candidate& c : q.candidates) {
    if (c.path.empty()) continue;
    const double d = geodesic_(c.path.back(), goal_);
    if (here - d < min_progress_) continue;
    const double detour = std::max(0.0, pathLength(c.path) - (c.path.back() - c.path.front()).norm());
    if (d + detour < best_score) {
      best_score = d + detour;
      best = d;
      choice.candidate = c.id;
    }
  }
  if (choice.candidate < 0) {
    choice.candidate = kNoSafeCandidate;
    thought << ", no candidate gets closer: recover";
  } else {
    thought << ", candidate " << shownNumber(q, choice.candidate) << " leaves " << std::lround(best * 100) / 100.0 << " m";
  }
  choice.thought = thought.str();
  return choice;
}

PathChoice HeuristicPathAgent::choose(const PathAgentQuery& q) {
  PathChoice choice;
  // Clauses of the instruction and their direction cues.
  std::string text = q.instruction;
  std::transform(text.begin(), text.end(), text.begin(), [](unsigned char c) { return std::tolower(c); });
  std::vector<std::string> clauses;
  std::string current;
  std::istringstream words(text);
  std::string word;
  while (words >> word) {
    const bool ends = word.back() == ',' || word.back() == '.';
    if (word == "and" || word == "then") {
      if (!current.empty()) clauses.push_back(current);
      current.clear();
      continue;
    }
    current += (current.empty() ? "" : " ") + word;
    if (ends) {
      clauses.push_back(current);
      current.clear();
    }
  }
  if (!current.empty()) clauses.push_back(current);
  // The final clause ("stop by the fridge") is where to stop, not a move.
  const size_t moves = clauses.size() > 1 ? clauses.size() - 1 : 1;
  if (static_cast<size_t>(q.decision) >= moves) {
    choice.thought = "heuristic: instruction clauses done: stop";
    return choice;
  }
  if (q.candidates.empty()) {
    choice.candidate = kNoSafeCandidate;
    choice.thought = "heuristic: no safe candidate";
    return choice;
  }
  // An instruction with no words but "and"/"then" (or none) has no clause: go straight ahead.
  const std::string clause = clauses.empty() ? std::string() : clauses[static_cast<size_t>(q.decision)];
  ViewDirection want = ViewDirection::kFront;
  if (clause.find("left") != std::string::npos) want = ViewDirection::kLeft;
  if (clause.find("right") != std::string::npos) want = ViewDirection::kRight;
  if (clause.find("around") != std::string::npos || clause.find("back") != std::string::npos) want = ViewDirection::kBack;
  auto longest = [&](bool match) {
    int id = -1;
    double best = -1;
    for (const Candidate& c : q.candidates) {
      if (match && c.view != want) continue;
      const double l = pathLength(c.path);
      if (l > best) {
        best = l;
        id = c.id;
      }
    }
    return id;
  };
  choice.candidate = longest(true);
  if (choice.candidate < 0) choice.candidate = longest(false);
  choice.thought = "heuristic: \"" + clause + "\" -> " + viewName(want) + " view, candidate " +
                   std::to_string(shownNumber(q, choice.candidate));
  return choice;
}

}  // namespace aonav::llm
