// The synthetic generator: deterministic, readable as a native dataset, and its ground truth
// agrees with an independent computation from the files it wrote.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

#include "semsuper/io/dataset.h"
#include "semsuper/io/json.h"
#include "semsuper/io/tracks.h"
#include "semsuper/synth/synth.h"

using namespace semsuper;
namespace fs = std::filesystem;

namespace {
fs::path temp_dir(const char* name) {
  const auto d = fs::temp_directory_path() / (std::string("semsuper-synth-") + name + "-" +
                                              std::to_string(std::random_device{}()));
  fs::create_directories(d);
  return d;
}
}  // namespace

TEST_CASE("synth: the tiny preset writes a native dataset whose ground truth checks out",
          "[synth]") {
  auto params = synth::preset("tiny", true);
  params.frames = 8;
  const auto dir = temp_dir("tiny");
  synth::write_dataset(params, dir);

  const auto d = io::Dataset::open(dir);
  REQUIRE(d.frame_count() == 8);
  REQUIRE(d.classes().size() == 4);
  CHECK(d.classes().classes[synth::kTool].role == io::ClassRole::tool);
  REQUIRE(d.tracks_file());
  const auto tracks = io::read_tracks(*d.tracks_file());
  REQUIRE(tracks.point_count == 60);
  REQUIRE(tracks.frame_ids.size() == 8);
  REQUIRE(tracks.boundary_distance_px.size() == 60);
  const auto& cam = d.camera();

  std::size_t visible = 0, checked_depth = 0, near_boundary = 0;
  for (std::size_t f = 0; f < tracks.frame_ids.size(); ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "%06zu", f);
    const auto depth =
        io::read_image(dir / "ground_truth" / "depth" / (std::string(name) + ".exr"));
    const auto labels =
        io::read_image(dir / "ground_truth" / "labels" / (std::string(name) + ".png"));
    for (std::size_t p = 0; p < tracks.point_count; ++p) {
      const auto& e = tracks.at(f, p);
      REQUIRE(e.has_xyz);
      // Independent check 1: the 2-D track is the pinhole projection of the 3-D one.
      const double u = cam.fx * e.xyz[0] / e.xyz[2] + cam.cx,
                   v = cam.fy * e.xyz[1] / e.xyz[2] + cam.cy;
      REQUIRE(std::abs(u - e.x) < 1e-3);
      REQUIRE(std::abs(v - e.y) < 1e-3);
      if (f == 0) REQUIRE(e.visible);  // every track starts visible
      if (!e.visible) continue;
      ++visible;
      // Independent check 2: the clean depth map at the track's pixel is the track's depth,
      // and the pixel is tissue.
      const auto x = static_cast<std::uint32_t>(std::lround(e.x)),
                 y = static_cast<std::uint32_t>(std::lround(e.y));
      const float z = depth.at(x, y);
      const int cls = static_cast<int>(std::lround(labels.at(x, y) * 255.0f));
      CHECK((cls == synth::kUpperTissue || cls == synth::kLowerTissue));
      CHECK(std::abs(z - e.xyz[2]) < 0.0015f);
      ++checked_depth;
    }
  }
  CHECK(visible > 8 * 60 * 3 / 4);  // most points stay visible (the tool hides a few)
  CHECK(checked_depth == visible);

  // Independent check 3: distances to the nearest boundary, from the written label map.
  const auto labels0 = io::read_image(dir / "ground_truth" / "labels" / "000000.png");
  for (std::size_t p = 0; p < tracks.point_count; ++p) {
    const auto& e = tracks.at(0, p);
    double best = 1e9;
    for (std::uint32_t y = 0; y < labels0.height; ++y)
      for (std::uint32_t x = 0; x < labels0.width; ++x) {
        const float c = labels0.at(x, y);
        bool boundary = false;
        if (x > 0 && labels0.at(x - 1, y) != c) boundary = true;
        if (x + 1 < labels0.width && labels0.at(x + 1, y) != c) boundary = true;
        if (y > 0 && labels0.at(x, y - 1) != c) boundary = true;
        if (y + 1 < labels0.height && labels0.at(x, y + 1) != c) boundary = true;
        if (boundary)
          best = std::min(best,
                          std::hypot(x - static_cast<double>(e.x), y - static_cast<double>(e.y)));
      }
    CHECK(std::abs(best - tracks.boundary_distance_px[p]) < 1e-3);
    if (best < 4.0) ++near_boundary;
  }
  CHECK(near_boundary >= 15);  // many points near class boundaries, as in the paper's trials

  // The semantics are probabilities per class; the noisy ones still mostly agree with the
  // ground truth away from boundaries.
  const auto frame = d.load(3);
  REQUIRE(frame.class_count == 4);
  char name[16];
  std::snprintf(name, sizeof name, "%06d", 3);
  const auto gt3 = io::read_image(dir / "ground_truth" / "labels" / (std::string(name) + ".png"));
  std::size_t agree = 0;
  for (std::size_t i = 0; i < frame.labels.size(); ++i)
    if (frame.labels[i] == static_cast<std::uint8_t>(std::lround(gt3.pixels[i] * 255.0f))) ++agree;
  CHECK(agree > frame.labels.size() * 8 / 10);
  CHECK(agree < frame.labels.size());  // noisy: not identical
  // Depth is noisy, has holes, and is in metres.
  std::size_t holes = 0;
  for (float z : frame.depth_m) holes += z == 0.0f;
  CHECK(holes > 0);
  CHECK(holes < frame.depth_m.size() / 10);
  fs::remove_all(dir);
}

TEST_CASE("synth: deterministic for a seed, different across seeds", "[synth]") {
  auto p = synth::preset("tiny");
  const synth::SceneGenerator a(p), b(p);
  const auto fa = a.render(5), fb = b.render(5);
  CHECK(fa.rgb.pixels == fb.rgb.pixels);
  CHECK(fa.depth_m == fb.depth_m);
  CHECK(fa.probabilities == fb.probabilities);
  p.seed = 2;
  const synth::SceneGenerator c(p);
  CHECK(c.render(5).depth_m != fa.depth_m);
}

TEST_CASE("synth: the scene deforms and the clean variant follows the ground-truth labels",
          "[synth]") {
  const auto p = synth::preset("tiny");
  const synth::SceneGenerator g(p);
  const auto t = g.tracks();
  // Frame 10 is the peak of the push-tug cycle: points moved by several pixels.
  double max_motion = 0;
  for (std::size_t i = 0; i < t.point_count; ++i)
    max_motion = std::max(max_motion, std::hypot(double(t.at(10, i).x - t.at(0, i).x),
                                                 double(t.at(10, i).y - t.at(0, i).y)));
  CHECK(max_motion > 3.0);
  const auto f = g.render(0);
  std::size_t agree = 0;
  const std::size_t n = f.labels.size();
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t best = 0;
    for (std::size_t c = 1; c < 4; ++c)
      if (f.probabilities[c * n + i] > f.probabilities[best * n + i]) best = c;
    agree += best == f.labels[i];
  }
  CHECK(agree >= n - n / 500);  // the soft-max of a blur can lose one-pixel-thin structures
  CHECK_THROWS_AS(synth::preset("nope"), std::invalid_argument);
  auto bad = p;
  bad.width = 3;
  CHECK_THROWS_AS(synth::SceneGenerator(bad), std::invalid_argument);
}

TEST_CASE("synth: the room preset is a room-scale scene with motion depth cannot see", "[synth]") {
  // Half size to keep the test short: every pixel figure is half the 640x480 one.
  auto params = synth::preset("room", true);
  params.width = 320;
  params.height = 240;
  const synth::SceneGenerator gen(params);
  CHECK(gen.camera().fx == Approx(517.0 / 2));
  const auto f0 = gen.render(0), f10 = gen.render(10), f11 = gen.render(11), f35 = gen.render(35);
  std::vector<float> tissue;
  for (std::size_t i = 0; i < f0.labels.size(); ++i)
    if (f0.labels[i] == synth::kUpperTissue || f0.labels[i] == synth::kLowerTissue)
      tissue.push_back(f0.clean_depth_m[i]);
  REQUIRE(tissue.size() > f0.labels.size() / 2);
  std::sort(tissue.begin(), tissue.end());
  CHECK(tissue[tissue.size() / 20] > 0.6f);  // 0.6-1.5 m away
  CHECK(tissue[tissue.size() * 19 / 20] < 1.5f);
  // The band slides along itself: some points jump >= 60 px (at 640) between frames 10 and
  // 11 and move ~100 px by frame 35, while the sheet under it stays within a few pixels.
  float jump = 0, far = 0, sheet = 0;
  for (std::size_t k = 0; k < f0.track_points.size(); ++k) {
    const auto &a = f10.track_points[k], &b = f11.track_points[k], &c = f35.track_points[k];
    const auto& o = f0.track_points[k];
    const float step = std::hypot(b.x - a.x, b.y - a.y), total = std::hypot(c.x - o.x, c.y - o.y);
    if (step > 10) {
      jump = std::max(jump, step);
      far = std::max(far, total);
    } else {
      sheet = std::max(sheet, step);
    }
  }
  CHECK(2 * jump >= 60.0f);
  CHECK(2 * far >= 95.0f);
  CHECK(2 * far <= 110.0f);
  CHECK(2 * sheet < 8.0f);
  // Depth noise of a structured-light sensor at 1.2 m: millimetres, not the endoscope's 0.4.
  double sq = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < f0.depth_m.size(); ++i)
    if (f0.depth_m[i] > 0 && f0.clean_depth_m[i] > 0 &&
        std::abs(f0.depth_m[i] - f0.clean_depth_m[i]) < 0.05f) {
      const double d = f0.depth_m[i] - f0.clean_depth_m[i];
      sq += d * d;
      ++n;
    }
  REQUIRE(n > 1000);
  CHECK(std::sqrt(sq / static_cast<double>(n)) > 0.002);
  CHECK(std::sqrt(sq / static_cast<double>(n)) < 0.008);
}
