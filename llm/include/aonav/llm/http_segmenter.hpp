// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
#include <string>

#include "aonav/common/affordance_segmenter.hpp"
#include "aonav/llm/http_client.hpp"
#include "aonav/llm/redaction.hpp"

namespace aonav::llm {

/// A client for an external ground-segmentation service (Grounded-SAM-like).
///
/// Protocol: `POST <url>` with the view's RGB as a PNG body (`Content-Type: image/png`) and the
/// text prompt in the `X-Prompt` header ("ground" by default). The service answers `200` with a
/// single-channel 8-bit PNG of the same size: non-zero = ground. Anything else (other status, a
/// mask of another size, not a PNG) is an Error naming what was wrong; retries follow RetryParams,
/// and one call takes at most RetryParams::step_deadline_s and max_response_bytes. Credentials in
/// the URL (key= parameters) are redacted from errors and name().
class HttpGroundSegmenter final : public AffordanceSegmenter {
 public:
  HttpGroundSegmenter(std::string url, const RetryParams& retry, std::string prompt = "ground");
  ~HttpGroundSegmenter() override;
  Expected<GroundMask> segment(const ObservationView& view, const AgentPose& agent) const override;
  std::string name() const override { return "http:" + redactCredentials(url_); }

 private:
  std::string url_;
  std::string prompt_;
  std::unique_ptr<HttpClient> http_;
};

}  // namespace aonav::llm
