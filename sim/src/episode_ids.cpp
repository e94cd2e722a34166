// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/episode_ids.hpp"

#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"

namespace aonav::sim {

namespace {

using nlohmann::json;

void addId(EpisodeIdList& list, std::map<std::string, std::string>& seen, const std::string& id,
           const std::string& where) {
  if (id.empty()) throw InvalidArgument(list.source + " " + where + ": empty episode id");
  const auto [it, added] = seen.emplace(id, where);
  if (!added) {
    throw InvalidArgument(list.source + " " + where + ": episode " + shortPrefix(id, 40) + " is given twice (first at " +
                          it->second + ")");
  }
  list.ids.push_back(id);
  list.where.push_back(where);
}

}  // namespace

EpisodeIdList parseEpisodeIds(const std::string& text, const std::string& source) {
  EpisodeIdList list;
  list.source = source;
  std::map<std::string, std::string> seen;
  const size_t first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && text[first] == '[') {
    requireJsonNesting(text, source);
    json doc;
    try {
      doc = json::parse(text);
    } catch (const json::exception& e) {
      throw InvalidArgument(source + ": not valid JSON: " + e.what());
    }
    for (size_t i = 0; i < doc.size(); ++i) {
      const json& item = doc[i];
      const std::string where = "[" + std::to_string(i) + "]";
      if (item.is_string()) {
        addId(list, seen, item.get<std::string>(), where);
      } else if (item.is_number_integer()) {
        addId(list, seen, item.dump(), where);
      } else {
        throw InvalidArgument(source + " " + where + " = " + shortPrefix(item.dump()) +
                              ": expected an episode id (a string or an integer)");
      }
    }
  } else {
    size_t start = 0;
    int line_number = 0;
    while (start <= text.size()) {
      size_t end = text.find('\n', start);
      if (end == std::string::npos) end = text.size();
      ++line_number;
      std::string line = text.substr(start, end - start);
      start = end + 1;
      const size_t hash = line.find('#');
      if (hash != std::string::npos) line.erase(hash);
      const size_t begin = line.find_first_not_of(" \t\r");
      if (begin == std::string::npos) continue;
      const size_t last = line.find_last_not_of(" \t\r");
      const std::string id = line.substr(begin, last - begin + 1);
      const std::string where = "line " + std::to_string(line_number);
      if (id.find_first_of(" \t") != std::string::npos) {
        throw InvalidArgument(source + " " + where + ": \"" + shortPrefix(id, 40) + "\" holds more than one id (one per line)");
      }
      addId(list, seen, id, where);
    }
  }
  if (list.ids.empty()) {
    throw InvalidArgument(source + ": no episode id (one per line, or a JSON list of strings or integers)");
  }
  return list;
}

EpisodeIdList readEpisodeIds(const std::string& filename) {
  return parseEpisodeIds(readTextFile(filename, kMaxEpisodeIdFileBytes, "the episode id file limit"), filename);
}

EpisodeSet selectEpisodes(const EpisodeSet& set, const EpisodeIdList& ids, const std::string& episodes_file) {
  std::set<std::string> present;
  for (const Episode& e : set.episodes) present.insert(e.episode_id);
  for (size_t i = 0; i < ids.ids.size(); ++i) {
    if (present.count(ids.ids[i]) == 0) {
      throw InvalidArgument(ids.source + " " + ids.where[i] + ": episode " + shortPrefix(ids.ids[i], 40) +
                            " is not in " + episodes_file);
    }
  }
  const std::set<std::string> wanted(ids.ids.begin(), ids.ids.end());
  EpisodeSet out;
  out.extra_json = set.extra_json;
  for (const Episode& e : set.episodes) {
    if (wanted.count(e.episode_id) > 0) out.episodes.push_back(e);
  }
  return out;
}

}  // namespace aonav::sim
