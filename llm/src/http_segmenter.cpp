// SPDX-License-Identifier: Apache-2.0
#include "aonav/llm/http_segmenter.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "aonav/llm/redaction.hpp"

namespace aonav::llm {

HttpGroundSegmenter::HttpGroundSegmenter(std::string url, const RetryParams& retry, std::string prompt)
    : url_(std::move(url)), prompt_(std::move(prompt)), http_(std::make_unique<HttpClient>(retry)) {}

HttpGroundSegmenter::~HttpGroundSegmenter() = default;

Expected<GroundMask> HttpGroundSegmenter::segment(const ObservationView& view, const AgentPose&) const {
  if (!view.rgb.consistent() || view.rgb.channels != 3) {
    return Error{"no_rgb", std::string("view ") + viewName(view.direction) + " has no RGB image"};
  }
  cv::Mat rgb(view.rgb.height, view.rgb.width, CV_8UC3, const_cast<std::uint8_t*>(view.rgb.data.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<unsigned char> png;
  cv::imencode(".png", bgr, png);
  HttpRequest request;
  request.url = url_;
  request.headers = {"Content-Type: image/png", "X-Prompt: " + prompt_};
  request.body.assign(png.begin(), png.end());
  // One segmentation costs at most one step deadline, however the service stalls.
  request.deadline = std::chrono::steady_clock::now() +
                     std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                         std::chrono::duration<double>(http_->params().step_deadline_s));
  const HttpResult result = http_->post(request);
  if (!result.ok()) {
    return Error{"segmentation_service", redactCredentials(url_) + ": " + redactCredentials(result.error) + " after " +
                                             std::to_string(result.attempts) + " attempt(s)"};
  }
  const std::vector<unsigned char> bytes(result.body.begin(), result.body.end());
  const cv::Mat mask = cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
  if (mask.empty()) return Error{"segmentation_service", redactCredentials(url_) + ": the answer is not a PNG mask"};
  if (mask.cols != view.rgb.width || mask.rows != view.rgb.height) {
    return Error{"segmentation_service", redactCredentials(url_) + ": mask is " + std::to_string(mask.cols) + "x" + std::to_string(mask.rows) +
                                             ", the view " + std::to_string(view.rgb.width) + "x" + std::to_string(view.rgb.height)};
  }
  GroundMask out(mask.cols, mask.rows, 1, 0);
  for (int v = 0; v < mask.rows; ++v) {
    for (int u = 0; u < mask.cols; ++u) out.at(u, v) = mask.at<std::uint8_t>(v, u) ? 255 : 0;
  }
  return out;
}

}  // namespace aonav::llm
