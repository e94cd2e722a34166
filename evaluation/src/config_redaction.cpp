// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/config_redaction.hpp"

#include <algorithm>

#include "aonav/llm/redaction.hpp"

namespace aonav::evaluation {

std::vector<std::string> configuredApiKeys(const executive::AonavConfig& config, const executive::SecretLookup& secrets) {
  // Both providers' usual variables too: a key for the other provider may be set and echoed.
  std::vector<std::string> names = {config.low.http.api_key_env, config.high.http.api_key_env, "OPENAI_API_KEY",
                                    "GEMINI_API_KEY"};
  std::vector<std::string> keys;
  for (const std::string& name : names) {
    if (name.empty()) continue;
    auto value = secrets(name);
    if (value && !value->empty() && std::find(keys.begin(), keys.end(), *value) == keys.end()) {
      keys.push_back(std::move(*value));
    }
  }
  return keys;
}

std::string redactedConfigYaml(const executive::AonavConfig& config, const executive::SecretLookup& secrets) {
  return llm::redactCredentials(config.effective_yaml, configuredApiKeys(config, secrets));
}

}  // namespace aonav::evaluation
