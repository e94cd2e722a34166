// SPDX-License-Identifier: Apache-2.0
#include "aonav/llm/http_segmenter.hpp"

#include <atomic>
#include <chrono>
#include <thread>

#include <gtest/gtest.h>
#include <httplib.h>
#include <opencv2/imgcodecs.hpp>

namespace aonav::llm {
namespace {

// A segmentation service on 127.0.0.1: ground is the bottom half of the image.
class FakeSegmentationService {
 public:
  explicit FakeSegmentationService(int answer_width_delta = 0) {
    server_.Post("/segment", [=](const httplib::Request& req, httplib::Response& res) {
      prompt_ = req.get_header_value("X-Prompt");
      const std::vector<unsigned char> bytes(req.body.begin(), req.body.end());
      const cv::Mat image = cv::imdecode(bytes, cv::IMREAD_COLOR);
      if (image.empty()) {
        res.status = 400;
        return;
      }
      cv::Mat mask(image.rows, image.cols + answer_width_delta, CV_8UC1, cv::Scalar(0));
      mask.rowRange(image.rows / 2, image.rows).setTo(1);
      std::vector<unsigned char> png;
      cv::imencode(".png", mask, png);
      res.set_content(std::string(png.begin(), png.end()), "image/png");
    });
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
    while (!server_.is_running()) std::this_thread::yield();
  }
  ~FakeSegmentationService() {
    server_.stop();
    thread_.join();
  }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/segment"; }
  std::string prompt_;

 private:
  httplib::Server server_;
  int port_ = 0;
  std::thread thread_;
};

ObservationView view(int w, int h) {
  ObservationView v;
  v.rgb = RgbImage(w, h, 3, 90);
  v.intrinsics = CameraIntrinsics::fromHfov(w, h, kPi / 2);
  return v;
}

TEST(HttpGroundSegmenter, SendsAPngAndReadsTheMask) {
  FakeSegmentationService service;
  RetryParams retry;
  retry.max_attempts = 1;
  const HttpGroundSegmenter segmenter(service.url(), retry);
  const auto mask = segmenter.segment(view(40, 30), AgentPose{});
  ASSERT_TRUE(mask) << mask.error().message;
  EXPECT_EQ(mask->at(5, 5), 0);
  EXPECT_EQ(mask->at(5, 25), 255);
  EXPECT_EQ(service.prompt_, "ground");
}

TEST(HttpGroundSegmenter, AWrongSizeOrADeadServiceIsANamedError) {
  FakeSegmentationService service(3);
  RetryParams retry;
  retry.max_attempts = 1;
  const auto wrong = HttpGroundSegmenter(service.url(), retry).segment(view(40, 30), AgentPose{});
  ASSERT_FALSE(wrong);
  EXPECT_NE(wrong.error().message.find("43x30"), std::string::npos);
  const auto dead = HttpGroundSegmenter("http://127.0.0.1:9/segment", retry).segment(view(8, 8), AgentPose{});
  ASSERT_FALSE(dead);
  EXPECT_EQ(dead.error().code, "segmentation_service");
  EXPECT_FALSE(HttpGroundSegmenter(service.url(), retry).segment(ObservationView{}, AgentPose{}));
}


// Issue 11: a stalling service costs one step deadline, and a key in its URL is never printed.
TEST(HttpGroundSegmenter, AStallingServiceIsBoundedByTheStepDeadlineAndItsUrlIsRedacted) {
  httplib::Server stall;
  std::atomic<bool> stopping{false};
  stall.Post("/segment", [&](const httplib::Request&, httplib::Response& res) {
    for (int i = 0; i < 300 && !stopping; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    res.status = 500;
  });
  const int port = stall.bind_to_any_port("127.0.0.1");
  std::thread thread([&] { stall.listen_after_bind(); });
  RetryParams retry;
  retry.max_attempts = 4;
  retry.timeout_s = 2.0;
  retry.initial_backoff_s = 0.01;
  retry.step_deadline_s = 0.8;
  const std::string url = "http://127.0.0.1:" + std::to_string(port) + "/segment?key=AIzaSegmentKey123";
  const HttpGroundSegmenter segmenter(url, retry);
  const auto t0 = std::chrono::steady_clock::now();
  const auto mask = segmenter.segment(view(8, 8), AgentPose{});
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  stopping = true;
  stall.stop();
  thread.join();
  ASSERT_FALSE(mask);
  EXPECT_LT(s, 1.5) << "4 attempts x 2 s without the deadline";
  EXPECT_EQ(mask.error().message.find("AIzaSegmentKey123"), std::string::npos) << mask.error().message;
  EXPECT_EQ(segmenter.name().find("AIzaSegmentKey123"), std::string::npos) << segmenter.name();
}

}  // namespace
}  // namespace aonav::llm
