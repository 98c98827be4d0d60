// semsuper::rosio without a bag: time matching (sync.h) and message conversions (messages.h).
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>

#include "semsuper/rosio/messages.h"
#include "semsuper/rosio/sync.h"

using namespace semsuper;

TEST_CASE("match_frames: nearest within the tolerance, out-of-order stamps, drops reported") {
  // Left images at 30 Hz given out of order; depth jittered by 4 ms and missing frame 3; joint
  // states (optional) missing frame 1.
  const std::vector<double> left = {0.0, 2 / 30.0, 1 / 30.0, 4 / 30.0, 3 / 30.0};
  rosio::StampStream depth{
      "/depth", true, {4 / 30.0 + 0.004, 0.004, 2 / 30.0 - 0.004, 1 / 30.0 + 0.004}};
  rosio::StampStream joints{"/js", false, {0.001, 2 / 30.0, 3 / 30.0, 4 / 30.0}};
  const auto m = rosio::match_frames(left, {depth, joints}, 0.015);
  REQUIRE(m.frames.size() == 4);  // frame 3 dropped
  const std::vector<std::int64_t> ids = {0, 1, 2, 4};
  for (std::size_t k = 0; k < 4; ++k) {
    const double t = static_cast<double>(ids[k]) / 30.0;
    CHECK(m.frames[k].id == ids[k]);
    CHECK(left[m.frames[k].reference] == Approx(t));
    REQUIRE(m.frames[k].others[0]);
    CHECK(std::abs(depth.stamps_s[*m.frames[k].others[0]] - t) < 0.005);
  }
  CHECK_FALSE(m.frames[1].others[1]);  // no joint state for frame 1, kept
  REQUIRE(m.reports.size() == 2);      // frame 1: its joint state; frame 3: its depth
  CHECK(m.reports[0].id == 1);
  CHECK_FALSE(m.reports[0].dropped);
  CHECK(m.reports[1].id == 3);
  CHECK(m.reports[1].stream == "/depth");
  CHECK(m.reports[1].dropped);
  CHECK(m.reports[1].nearest_s == Approx(1 / 30.0 + 0.004));  // frames 2 and 4, 4 ms off
  // A tolerance below the jitter drops every frame the depth stream has.
  CHECK(rosio::match_frames(left, {depth}, 0.003).frames.empty());
  CHECK(rosio::nearest({}, 1.0) == std::nullopt);
  CHECK(*rosio::nearest({0.0, 1.0, 2.0}, 1.5) == 1);  // ties: the earlier
  CHECK(*rosio::nearest({0.0, 1.0, 2.0}, 7.0) == 2);
}

namespace {
// An image as the bridge hands it over (cv_bridge's Mat and the message's encoding).
rosio::DecodedImage make(const std::string& encoding, int w, int h, int type, const void* p) {
  return {cv::Mat(h, w, type, const_cast<void*>(p)).clone(), encoding};
}
}  // namespace

TEST_CASE("messages: colour, depth and segmentation encodings") {
  const std::uint8_t bgr[] = {10, 20, 30, 40, 50, 60};  // 2x1
  const auto rgb = rosio::to_rgb(make("bgr8", 2, 1, CV_8UC3, bgr));
  REQUIRE(rgb.pixels.size() == 6);
  CHECK(rgb.pixels[0] == 30.0f * (1.0f / 255.0f));
  CHECK(rgb.pixels[2] == 10.0f * (1.0f / 255.0f));
  const std::uint8_t grey[] = {255, 0};
  const auto g = rosio::to_rgb(make("mono8", 2, 1, CV_8UC1, grey));
  CHECK(g.pixels[1] == 1.0f);
  CHECK(g.pixels[3] == 0.0f);
  const float f32[] = {0.5f, NAN};
  const auto d = rosio::to_depth_m(make("32FC1", 2, 1, CV_32FC1, f32), 0.001);
  CHECK(d == std::vector<float>{0.5f, 0.0f});
  const std::uint16_t mm[] = {1234, 0};
  const auto d16 = rosio::to_depth_m(make("16UC1", 2, 1, CV_16UC1, mm), 0.001);
  CHECK(d16[0] == Approx(1.234));
  const float neg[] = {-1.0f, 0.0f};
  CHECK_THROWS_WITH(rosio::to_depth_m(make("32FC1", 2, 1, CV_32FC1, neg), 0.001),
                    Catch::Contains("negative depth"));
  CHECK_THROWS_WITH(rosio::to_rgb(make("32FC1", 2, 1, CV_32FC1, f32)),
                    Catch::Contains("not supported"));

  io::Frame frame;
  const std::uint8_t ids[] = {2, 0};
  rosio::to_semantics(make("mono8", 2, 1, CV_8UC1, ids), 3, frame);
  CHECK(frame.labels == std::vector<std::uint8_t>{2, 0});
  CHECK(frame.probabilities == std::vector<float>{0, 1, 0, 0, 1, 0});
  CHECK_THROWS_WITH(rosio::to_semantics(make("mono8", 2, 1, CV_8UC1, ids), 2, frame),
                    Catch::Contains("class id 2"));
  const float scores[] = {0.2f, 0.8f, 0.9f, 0.1f};  // 2 pixels x 2 classes, interleaved
  rosio::to_semantics(make("32FC2", 2, 1, CV_32FC2, scores), 2, frame);
  CHECK(frame.labels == std::vector<std::uint8_t>{1, 0});
  CHECK(frame.probabilities[0] == 0.2f);  // probabilities are kept (C x H x W)
  CHECK(frame.probabilities[2] == 0.8f);
  CHECK_THROWS_WITH(rosio::to_semantics(make("32FC2", 2, 1, CV_32FC2, scores), 3, frame),
                    Catch::Contains("2 channels"));
}

TEST_CASE("messages: camera infos, baseline from the right P, rectification") {
  rosio::CameraInfoData l, r;
  l.width = r.width = 640;
  l.height = r.height = 480;
  const double K[9] = {700, 0, 320, 0, 700, 240, 0, 0, 1};
  const double Pl[12] = {690, 0, 321, 0, 0, 690, 241, 0, 0, 0, 1, 0};
  const double Pr[12] = {690, 0, 325, -690 * 0.005, 0, 690, 241, 0, 0, 0, 1, 0};
  std::copy(K, K + 9, l.K);
  std::copy(Pl, Pl + 12, l.P);
  std::copy(Pr, Pr + 12, r.P);
  const auto c = rosio::camera_from_info(l, &r);
  CHECK(c.fx == 690);
  CHECK(c.cx == 321);
  REQUIRE(c.baseline_m);
  CHECK(*c.baseline_m == Approx(0.005));
  CHECK(rosio::disparity_offset_px(l, r) == 4);
  CHECK_FALSE(rosio::needs_rectification(l));
  l.D = {0.1, 0, 0, 0, 0};
  CHECK(rosio::needs_rectification(l));
  r.P[3] = 3.0;  // the right camera on the left
  CHECK_THROWS_WITH(rosio::camera_from_info(l, &r), Catch::Contains("to the right"));
  std::fill(l.P, l.P + 12, 0.0);
  std::fill(l.K, l.K + 9, 0.0);
  CHECK_THROWS_WITH(rosio::camera_from_info(l), Catch::Contains("focal length"));
}

TEST_CASE("compressedDepth: the codec's PNG variant, 32FC1 inverse depth and 16UC1 as is") {
  // 32FC1: depths from 3 cm to 37 cm, none (NaN, 0) and one beyond depth_max.
  cv::Mat z(7, 5, CV_32FC1);
  for (int k = 0; k < 35; ++k) z.at<float>(k) = 0.03f + 0.01f * static_cast<float>(k);
  z.at<float>(0) = std::nanf("");
  z.at<float>(1) = 0.0f;
  z.at<float>(2) = 12.0f;
  std::string format;
  const auto data = rosio::encode_compressed_depth(z, 10.0, 40.0, format);
  CHECK(format == "32FC1; compressedDepth png");
  REQUIRE(data.size() > 12);
  std::int32_t kind = -1;
  float A = 0, B = 0;
  std::memcpy(&kind, data.data(), 4);
  std::memcpy(&A, data.data() + 4, 4);
  std::memcpy(&B, data.data() + 8, 4);
  CHECK(kind == 0);  // inverse depth
  CHECK(A == 40.0f * 41.0f);
  CHECK(B == Approx(1.0f - A / 10.0f));
  CHECK(data[12] == 0x89);  // the PNG signature follows the 12-byte header
  CHECK(rosio::is_compressed_depth_format(format));
  CHECK_FALSE(rosio::is_compressed_depth_format("bgr8; png compressed bgr8"));
  const auto d = rosio::decode_compressed_depth(format, data);
  CHECK(d.encoding == "32FC1");
  REQUIRE(d.mat.type() == CV_32FC1);
  REQUIRE(d.mat.size() == z.size());
  for (int k = 0; k < 3; ++k) CHECK(std::isnan(d.mat.at<float>(k)));  // none, 0, beyond max
  for (int k = 3; k < 35; ++k) {
    const float want = z.at<float>(k), got = d.mat.at<float>(k);
    // One quantisation step of inverse depth: z^2 / A (the encoder truncates: never nearer).
    CHECK(got >= want * (1.0f - 1e-6f));
    CHECK(got - want <= 1.01f * want * want / A + 1e-7f);
  }
  const auto m = rosio::to_depth_m(d, 0.001);
  CHECK(m[0] == 0.0f);
  CHECK(m[20] == Approx(z.at<float>(20)).margin(1e-4));

  // 16UC1 (millimetres): the PNG is the depth, exactly.
  cv::Mat mm(3, 4, CV_16UC1);
  for (int k = 0; k < 12; ++k) mm.at<std::uint16_t>(k) = static_cast<std::uint16_t>(40 + 17 * k);
  const auto raw = rosio::encode_compressed_depth(mm, 10.0, 40.0, format);
  CHECK(format == "16UC1; compressedDepth png");
  const auto r = rosio::decode_compressed_depth(format, raw);
  REQUIRE(r.mat.type() == CV_16UC1);
  CHECK(cv::countNonZero(r.mat != mm) == 0);
  CHECK(rosio::to_depth_m(r, 0.001)[1] == Approx(0.057));

  // What the codec does not read, and what it cannot write.
  CHECK_THROWS_WITH(rosio::decode_compressed_depth("32FC1; compressedDepth rvl", data),
                    Catch::Contains("RVL"));
  CHECK_THROWS_WITH(rosio::decode_compressed_depth("8UC1; compressedDepth png", data),
                    Catch::Contains("'8UC1' is not supported"));
  CHECK_THROWS_WITH(rosio::decode_compressed_depth(format, std::vector<std::uint8_t>(12, 0)),
                    Catch::Contains("12-byte header"));
  cv::Mat near(1, 1, CV_32FC1, cv::Scalar(0.01f));
  CHECK_THROWS_WITH(rosio::encode_compressed_depth(near, 10.0, 40.0, format),
                    Catch::Contains("below the quantisation's range"));
}
