// SPDX-License-Identifier: Apache-2.0
#include "aonav/llm/answer_parser.hpp"

#include <cmath>

#include <algorithm>
#include <cctype>

#include <nlohmann/json.hpp>

#include "aonav/common/json_nesting.hpp"
#include "aonav/common/text.hpp"

namespace aonav::llm {

using nlohmann::json;

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// Every balanced {...} block that parses as a JSON object, fenced blocks first.
std::vector<json> jsonObjects(const std::string& text) {
  std::vector<json> out;
  std::vector<std::string> sources;
  for (size_t pos = text.find("```"); pos != std::string::npos; pos = text.find("```", pos)) {
    const size_t start = text.find('\n', pos);
    const size_t end = start == std::string::npos ? std::string::npos : text.find("```", start);
    if (end == std::string::npos) break;
    sources.push_back(text.substr(start + 1, end - start - 1));
    pos = end + 3;
  }
  sources.push_back(text);
  for (const std::string& src : sources) {
    for (size_t i = 0; i < src.size(); ++i) {
      if (src[i] != '{') continue;
      int depth = 0;
      size_t end = std::string::npos;  // the brace that closes src[i], if any
      forEachJsonStructuralByte(src, i, [&](char c, size_t j) {
        if (c == '{') ++depth;
        if (c == '}' && --depth == 0) end = j;
        return end == std::string::npos;
      });
      if (end == std::string::npos) continue;
      const json parsed = json::parse(src.substr(i, end - i + 1), nullptr, false);
      if (parsed.is_object()) {
        out.push_back(parsed);
        i = end;
      }
    }
    if (!out.empty()) break;
  }
  return out;
}

// The value of a key matched case- and punctuation-insensitively ("New Planning" ~ "new_planning").
const json* findKey(const json& object, const std::string& wanted) {
  auto norm = [](const std::string& s) {
    std::string out;
    for (unsigned char c : s) {
      if (std::isalnum(c)) out += static_cast<char>(std::tolower(c));
    }
    return out;
  };
  const std::string w = norm(wanted);
  for (auto it = object.begin(); it != object.end(); ++it) {
    if (norm(it.key()) == w) return &it.value();
  }
  return nullptr;
}

// 12, "12", "#12", "marker 12" -> 12; anything else -> nullopt.
bool toId(const json& v, int& id) {
  if (v.is_number_integer()) {
    id = v.get<int>();
    return true;
  }
  if (v.is_number_float()) {
    const double d = v.get<double>();
    // Cast only what an int holds (a larger double is undefined behaviour to convert).
    if (!std::isfinite(d) || d < -2147483648.0 || d > 2147483647.0) return false;
    if (d != static_cast<int>(d)) return false;
    id = static_cast<int>(d);
    return true;
  }
  if (v.is_string()) {
    const std::string s = v.get<std::string>();
    const auto first = s.find_first_of("0123456789");
    if (first == std::string::npos) return false;
    const auto last = s.find_first_not_of("0123456789", first);
    const std::string digits = s.substr(first, last == std::string::npos ? std::string::npos : last - first);
    if (digits.size() > 6) return false;
    id = std::stoi(digits);
    return true;
  }
  return false;
}

// The search for JSON objects is quadratic in the worst case: longer answers are not parsed.
Error answerTooLong(const std::string& text) {
  return Error{"answer_too_long", "the answer is " + std::to_string(text.size()) + " bytes, beyond the " +
                                      std::to_string(kMaxAnswerChars) + " a usable answer may have"};
}

}  // namespace

Expected<LowLevelAnswer> parseLowLevelAnswer(const std::string& text, const std::set<int>& valid_ids, int max_paths) {
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) return Error{"empty_answer", "the model answered nothing"};
  if (text.size() > kMaxAnswerChars) return answerTooLong(text);
  const std::vector<json> objects = jsonObjects(text);
  const json* object = nullptr;
  for (const json& o : objects) {
    if (findKey(o, "Paths") || findKey(o, "Waypoints")) {
      object = &o;
      break;
    }
  }
  if (object == nullptr) return Error{"no_json", "no JSON object with \"Waypoints\" or \"Paths\" in the answer"};
  LowLevelAnswer answer;
  std::vector<int> waypoints;
  if (const json* w = findKey(*object, "Waypoints"); w && w->is_array()) {
    for (const json& v : *w) {
      int id = 0;
      if (toId(v, id)) waypoints.push_back(id);
    }
  }
  json path_list = json::array();
  if (const json* paths = findKey(*object, "Paths"); paths && paths->is_array()) {
    if (!paths->empty() && !paths->front().is_array()) {
      answer.repairs.push_back("a single path given as a flat list");
      path_list.push_back(*paths);
    } else {
      path_list = *paths;
    }
  }
  for (const json& p : path_list) {
    if (!p.is_array()) continue;
    std::vector<int> kept;
    for (const json& v : p) {
      int id = 0;
      if (!toId(v, id)) {
        answer.repairs.push_back("dropped a non-id " + v.dump());
      } else if (!valid_ids.count(id)) {
        answer.repairs.push_back("dropped unknown marker " + std::to_string(id));
      } else if (kept.empty() || kept.back() != id) {
        kept.push_back(id);
      }
    }
    if (!kept.empty()) answer.paths.push_back(kept);
  }
  if (answer.paths.empty()) {
    // Waypoints alone: each becomes a one-marker path.
    for (int id : waypoints) {
      if (valid_ids.count(id)) answer.paths.push_back({id});
    }
    if (!answer.paths.empty()) answer.repairs.push_back("waypoints without paths");
  }
  if (answer.paths.empty()) return Error{"no_paths", "no path with a valid marker id in the answer"};
  if (static_cast<int>(answer.paths.size()) > max_paths) {
    answer.repairs.push_back("kept the first " + std::to_string(max_paths) + " of " + std::to_string(answer.paths.size()) + " paths");
    answer.paths.resize(static_cast<size_t>(max_paths));
  }
  if (waypoints.size() != answer.paths.size()) answer.repairs.push_back("waypoint count differs: using each path's end");
  for (const auto& p : answer.paths) answer.waypoints.push_back(p.back());
  return answer;
}

Expected<HighLevelAnswer> parseHighLevelAnswer(const std::string& text, const std::set<int>& candidate_ids) {
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) return Error{"empty_answer", "the model answered nothing"};
  if (text.size() > kMaxAnswerChars) return answerTooLong(text);
  const std::vector<json> objects = jsonObjects(text);
  const json* object = nullptr;
  for (const json& o : objects) {
    if (findKey(o, "Action")) {
      object = &o;
      break;
    }
  }
  if (object == nullptr) return Error{"no_json", "no JSON object with an \"Action\" in the answer"};
  HighLevelAnswer answer;
  if (const json* t = findKey(*object, "Thought"); t && t->is_string()) answer.thought = t->get<std::string>();
  if (const json* p = findKey(*object, "New Planning"); p && p->is_string()) answer.new_planning = p->get<std::string>();
  const json& action = *findKey(*object, "Action");
  if (action.is_string() && lower(action.get<std::string>()).find("stop") != std::string::npos) {
    answer.candidate = -1;
    return answer;
  }
  int id = 0;
  if (!toId(action, id)) return Error{"no_action", "the Action " + shortPrefix(action.dump()) + " is neither an id nor Stop"};
  if (!candidate_ids.count(id)) return Error{"unknown_candidate", "the Action " + std::to_string(id) + " is not a candidate"};
  answer.candidate = id;
  return answer;
}

}  // namespace aonav::llm
