// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

#include "aonav/llm/llm_client.hpp"

namespace aonav::testing {

/// A provider at `url` (a FakeLlmServer URL) serving `model`, retrying after 10 ms.
inline llm::ProviderConfig localProvider(const std::string& url, const std::string& model) {
  llm::ProviderConfig c;
  c.base_url = url;
  c.model = model;
  c.retry.initial_backoff_s = 0.01;
  return c;
}

}  // namespace aonav::testing
