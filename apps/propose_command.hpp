// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace aonav::executive {
struct AonavConfig;
}  // namespace aonav::executive

namespace aonav::apps {

/// Options every command that reads the configuration takes.
struct ConfigOptions {
  std::string file;               ///< --config FILE
  std::vector<std::string> sets;  ///< --set key=value ...
};

struct ProposeOptions {
  ConfigOptions config;
  std::string observation;
  std::string instruction;
  std::string out;
  std::string goal;  ///< "x y z" for the oracle PathAgent
};

/// Exit code of a command that ran but whose model calls all failed (2 is bad input).
inline constexpr int kExitModelFailed = 3;

/// One proposal step on an observation; writes proposal.json (atomically) and pictures to `out`.
/// Returns 0, or kExitModelFailed when every model call of the step failed (the errors are in
/// proposal.json's "llm_errors" and on stderr). @throws InvalidArgument for bad input.
int runPropose(const ProposeOptions& options);

/// Reads an environment variable (API keys): the one place aonav reads the environment.
std::optional<std::string> environmentVariable(const std::string& name);
/// The values of the key variables that are set: both levels' api_key_env, and OPENAI_API_KEY and
/// GEMINI_API_KEY. For redacting what aonav prints and writes (llm::redactCredentials); never
/// written themselves.
std::vector<std::string> configuredApiKeys(const executive::AonavConfig& config);
/// The effective configuration as YAML with every credential redacted (the keys' values, and user
/// information or key parameters in a base_url): what `config --print` prints and run and
/// pseudolabels write as config.yaml.
std::string redactedConfigYaml(const executive::AonavConfig& config);
/// `aonav config --print`: the effective configuration as YAML.
int runConfigPrint(const ConfigOptions& options);

}  // namespace aonav::apps
