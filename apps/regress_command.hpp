// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

namespace aonav::apps {

struct RegressOptions {
  std::vector<std::string> paths;           ///< case folders or folders holding cases
  bool update = false;                      ///< rewrite expect.yaml from the current behaviour
  std::string report = "regress-report.json";
  std::vector<std::string> tags;            ///< run only cases with one of these tags
};

/// `aonav regress`: runs every case, prints a table, writes the JSON report; exit 1 on any
/// failing, erroring or unrecorded case (after --update: on a broken safety rule), 0 otherwise.
int runRegress(const RegressOptions& options);

struct CorpusOptions {
  std::string out;
  int view_size = 192;
};

/// `aonav corpus`: writes the starting corpus of generated cases.
int runCorpus(const CorpusOptions& options);

}  // namespace aonav::apps
