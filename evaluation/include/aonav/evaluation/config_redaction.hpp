// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include "aonav/executive/components.hpp"
#include "aonav/executive/config.hpp"

namespace aonav::evaluation {

/// The values of the key variables that `secrets` holds (the caller reads the environment): both
/// levels' api_key_env, and OPENAI_API_KEY and GEMINI_API_KEY, each once. For redacting what aonav
/// prints and writes (llm::redactCredentials); never written themselves.
std::vector<std::string> configuredApiKeys(const executive::AonavConfig& config, const executive::SecretLookup& secrets);
/// The effective configuration as YAML with every credential redacted (the keys' values, and user
/// information or key parameters in a base_url): what `config --print` prints and run and
/// pseudolabels write as config.yaml.
std::string redactedConfigYaml(const executive::AonavConfig& config, const executive::SecretLookup& secrets);

}  // namespace aonav::evaluation
