// Stereo depth: the matcher against Middlebury's Aloe ground truth (shipped by Debian's
// opencv-doc), against the synthetic scene's exact depth, and the calibration reader's forms
// and its one-line errors.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"
#include "semsuper/stereo/stereo.h"
#include "semsuper/synth/synth.h"

using namespace semsuper;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir(const char* name) {
  const auto d = fs::temp_directory_path() / (std::string("semsuper-stereo-") + name + "-" +
                                              std::to_string(std::random_device{}()));
  fs::create_directories(d);
  return d;
}

fs::path write(const fs::path& file, const std::string& text) {
  std::ofstream(file) << text;
  return file;
}

// Middlebury 2006 Aloe (full size, 1282x1110) as Debian's opencv-doc installs it; the ground
// truth PNG holds the disparity in pixels, 0 = unknown.
fs::path aloe_dir() {
  if (const char* d = std::getenv("SEMSUPER_OPENCV_DATA")) return d;
  return "/usr/share/doc/opencv-doc/examples/data";
}

std::vector<float> aloe_ground_truth() {
  auto gt = io::read_image(aloe_dir() / "aloeGT.png");
  for (auto& v : gt.pixels) v = std::round(v * 255.0f);
  return gt.pixels;
}

stereo::StereoCalibration calibration_of(const io::CameraInfo& camera, double baseline) {
  stereo::StereoCalibration c;
  c.left = camera;
  c.baseline_m = baseline;
  return c;
}

// Relative depth error on tissue pixels of one synthetic frame.
struct DepthCheck {
  double valid_fraction = 0, median_relative = 0, over_5_percent = 0;
};
DepthCheck check_depth(const std::vector<float>& z, const synth::SynthFrame& f) {
  std::vector<double> rel;
  std::size_t tissue = 0, bad = 0;
  for (std::size_t i = 0; i < z.size(); ++i) {
    if (f.labels[i] != synth::kUpperTissue && f.labels[i] != synth::kLowerTissue) continue;
    ++tissue;
    if (!(z[i] > 0)) continue;
    rel.push_back(std::abs(z[i] - f.clean_depth_m[i]) / f.clean_depth_m[i]);
    bad += rel.back() > 0.05;
  }
  DepthCheck c;
  if (rel.empty()) return c;
  std::sort(rel.begin(), rel.end());
  c.valid_fraction = static_cast<double>(rel.size()) / static_cast<double>(tissue);
  c.median_relative = rel[rel.size() / 2];
  c.over_5_percent = static_cast<double>(bad) / static_cast<double>(rel.size());
  return c;
}

}  // namespace

TEST_CASE("stereo: SGBM on Middlebury Aloe meets its ground truth", "[stereo]") {
  if (!fs::exists(aloe_dir() / "aloeGT.png")) {
    // scripts/install-deps.sh installs opencv-doc; CI must have it.
    REQUIRE(std::getenv("CI") == nullptr);
    WARN("opencv-doc is not installed (no " << (aloe_dir() / "aloeGT.png") << "): skipped");
    return;
  }
  const auto left = io::read_image(aloe_dir() / "aloeL.jpg");
  const auto right = io::read_image(aloe_dir() / "aloeR.jpg");
  const auto gt = aloe_ground_truth();
  REQUIRE(left.width == 1282);
  stereo::SgbmParams p;
  p.num_disparities = 256;  // the ground truth reaches 211 px
  const stereo::StereoDepth matcher({}, p);
  stereo::DisparityStats stats;
  const auto d = matcher.disparity(left, right, &stats);
  const auto s = stereo::score_disparity(d, gt);
  INFO("end-point error " << s.end_point_error << " px, bad 3 px " << s.bad_3px << ", density "
                          << s.density << ", left-right rejected " << stats.lr_rejected);
  // Measured: 0.71 px, 1.2 %, 82.8 % (docs/results.md). Swapped images, a wrong row or unpadded
  // matching (density 54 %) fail these.
  CHECK(s.end_point_error < 1.0);
  CHECK(s.bad_3px < 0.025);
  CHECK(s.density > 0.75);

  SECTION("the left-right check removes wrong matches") {
    auto q = p;
    q.lr_check = false;
    const auto unchecked =
        stereo::score_disparity(stereo::StereoDepth({}, q).disparity(left, right), gt);
    INFO("without the check: " << unchecked.end_point_error << " px, bad 3 px "
                               << unchecked.bad_3px);
    CHECK(unchecked.bad_3px > 1.3 * s.bad_3px);  // measured 1.97 % against 1.24 %
    CHECK(unchecked.density > s.density);
  }
  SECTION("swapped images do not match") {
    const auto swapped = stereo::score_disparity(matcher.disparity(right, left), gt);
    CHECK(swapped.density < 0.2);
  }
}

TEST_CASE("stereo: depth of the synthetic scene's rectified pair matches its exact depth",
          "[stereo]") {
  auto params = synth::preset("tiny");
  params.width = 320;
  params.height = 240;
  params.stereo_baseline_m = 0.005f;
  const synth::SceneGenerator gen(params);
  const auto frame = gen.render(7);
  REQUIRE(frame.right.width == 320);
  const stereo::StereoDepth matcher(calibration_of(gen.camera(), 0.005), {});
  const auto z = matcher.depth_from_disparity(matcher.disparity(frame.rgb, frame.right));
  const auto c = check_depth(z, frame);
  INFO("valid " << c.valid_fraction << ", median relative error " << c.median_relative
                << ", over 5 % " << c.over_5_percent);
  // Measured at 320x240: 98 % valid, median 1.1 % (0.2 px of ~19 px), 10 % over 5 %.
  CHECK(c.valid_fraction > 0.9);
  CHECK(c.median_relative < 0.03);
  CHECK(c.over_5_percent < 0.25);

  SECTION("a wrong baseline scales the depth") {
    const stereo::StereoDepth wrong(calibration_of(gen.camera(), 0.01), {});
    const auto c2 =
        check_depth(wrong.depth_from_disparity(wrong.disparity(frame.rgb, frame.right)), frame);
    CHECK(c2.median_relative > 0.9);
  }
  SECTION("process() removes tool pixels and masked pixels from the depth") {
    io::Frame f;
    f.rgb = frame.rgb;
    f.right = frame.right;
    f.labels = frame.labels;
    f.mask.assign(frame.labels.size(), 0);
    for (std::size_t i = 0; i < 320 * 40; ++i) f.mask[i] = 1;  // the top 40 rows
    matcher.process(f, synth::scene_classes(), "frame");
    std::size_t tool = 0, masked_with_depth = 0, tool_with_depth = 0;
    for (std::size_t i = 0; i < f.depth_m.size(); ++i) {
      tool += f.labels[i] == synth::kTool;
      tool_with_depth += f.labels[i] == synth::kTool && f.depth_m[i] > 0;
      masked_with_depth += f.mask[i] && f.depth_m[i] > 0;
    }
    CHECK(tool > 100);
    CHECK(tool_with_depth == 0);
    CHECK(masked_with_depth == 0);
    CHECK(check_depth(f.depth_m, frame).valid_fraction > 0.75);
  }
  SECTION("a raw calibration of the same (ideal) rig is rectified and gives the same depth") {
    const auto cam = gen.camera();
    const auto dir = temp_dir("raw");
    char m[256];
    std::snprintf(m, sizeof m,
                  "!!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n  data: [%.9f, 0., %.9f, 0., "
                  "%.9f, %.9f, 0., 0., 1.]\n",
                  cam.fx, cam.cx, cam.fy, cam.cy);
    const auto file = write(dir / "stereo.yml",
                            std::string("%YAML:1.0\nM1: ") + m + "M2: " + m +
                                "R: !!opencv-matrix\n  rows: 3\n  cols: 1\n  dt: d\n  data: [0., "
                                "0., 0.]\nT: !!opencv-matrix\n  rows: 3\n  cols: 1\n  dt: d\n  "
                                "data: [-5., 0., 0.]\ntranslation_unit: mm\n");
    const auto raw = stereo::read_stereo_calibration({file}, stereo::ImageState::automatic,
                                                     std::pair{cam.width, cam.height});
    REQUIRE(raw.rectify);
    CHECK(raw.left.fx == Approx(cam.fx).epsilon(0.02));
    CHECK(raw.baseline_m == Approx(0.005));
    io::Frame f;
    f.rgb = frame.rgb;
    f.right = frame.right;
    f.labels = frame.labels;
    stereo::StereoDepth(raw, {}).process(f, synth::scene_classes(), "frame");
    // The rectified frame is (nearly) the original one: its depth matches the exact depth.
    const auto c3 = check_depth(f.depth_m, frame);
    INFO("valid " << c3.valid_fraction << ", median relative error " << c3.median_relative);
    CHECK(c3.valid_fraction > 0.75);
    CHECK(c3.median_relative < 0.04);
    fs::remove_all(dir);
  }
  SECTION("a frame without a right image is an error naming it") {
    io::Frame f;
    f.rgb = frame.rgb;
    CHECK_THROWS_WITH(matcher.process(f, synth::scene_classes(), "rgb/000007.png"),
                      Catch::Contains("rgb/000007.png") && Catch::Contains("no right image"));
  }
}

TEST_CASE("stereo: calibration forms agree and bad files give one clear line", "[stereo]") {
  const auto dir = temp_dir("calib");
  const std::pair<std::uint32_t, std::uint32_t> size{640, 480};

  SECTION("P1/P2, Q and fx/cx/cy/baseline describe the same rectified pair") {
    const auto p = write(dir / "p.yml",
                         "%YAML:1.0\nP1: !!opencv-matrix\n  rows: 3\n  cols: 4\n  dt: d\n  data: "
                         "[700., 0., 320.5, 0., 0., 700., 240.25, 0., 0., 0., 1., 0.]\nP2: "
                         "!!opencv-matrix\n  rows: 3\n  cols: 4\n  dt: d\n  data: [700., 0., "
                         "322.5, -3.5, 0., 700., 240.25, 0., 0., 0., 1., 0.]\n");
    const auto q = write(dir / "q.xml",
                         "<?xml version=\"1.0\"?>\n<opencv_storage>\n<Q type_id=\"opencv-matrix\">"
                         "<rows>4</rows><cols>4</cols><dt>d</dt><data>1. 0. 0. -320.5 0. 1. 0. "
                         "-240.25 0. 0. 0. 700. 0. 0. 200. 400.</data></Q>\n</opencv_storage>\n");
    const auto s = write(dir / "s.json",
                         "{\"fx\": 700, \"cx\": 320.5, \"cy\": 240.25, \"baseline\": 5, "
                         "\"translation_unit\": \"mm\", \"doffs\": 2}");
    for (const auto& file : {p, q, s}) {
      INFO(file);
      const auto c = stereo::read_stereo_calibration({file}, stereo::ImageState::automatic, size);
      CHECK_FALSE(c.rectify);
      CHECK(c.left.fx == Approx(700));
      CHECK(c.left.cx == Approx(320.5));
      CHECK(c.left.cy == Approx(240.25));
      CHECK(c.baseline_m == Approx(0.005));
      CHECK(c.disparity_offset_px == Approx(2.0));
      CHECK(c.left.width == 640);
    }
  }

  SECTION("a raw pair is rectified by OpenCV") {
    // OpenCV's stereo_calib output split in two files, T in millimetres.
    const auto in = write(dir / "intrinsics.yml",
                          "%YAML:1.0\nM1: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n  data: "
                          "[534.8, 0., 335.7, 0., 534.8, 240.7, 0., 0., 1.]\nD1: !!opencv-matrix\n"
                          "  rows: 1\n  cols: 5\n  dt: d\n  data: [0.1, -0.2, 0., 0., 0.]\nM2: "
                          "!!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n  data: [534.8, 0., "
                          "334.6, 0., 534.8, 242.1, 0., 0., 1.]\nD2: !!opencv-matrix\n  rows: 1\n"
                          "  cols: 5\n  dt: d\n  data: [-0.1, 0.1, 0., 0., 0.]\n");
    const auto ex = write(dir / "extrinsics.yml",
                          "%YAML:1.0\ntranslation_unit: mm\nR: !!opencv-matrix\n  rows: 3\n  "
                          "cols: 1\n  dt: d\n  data: [0.001, 0.01, -0.002]\nT: !!opencv-matrix\n"
                          "  rows: 3\n  cols: 1\n  dt: d\n  data: [-5.1, 0.05, 0.1]\n");
    CHECK(stereo::find_calibration_files(dir) == std::vector<fs::path>{in, ex});
    const auto c = stereo::read_stereo_calibration({in, ex}, stereo::ImageState::automatic, size);
    CHECK(c.rectify);
    REQUIRE(c.maps);
    CHECK(c.baseline_m == Approx(0.0051).epsilon(0.01));
    CHECK(c.left.fx > 400);
    CHECK(c.left.fx < 700);
    CHECK(c.disparity_offset_px == Approx(0.0).margin(1e-9));  // CALIB_ZERO_DISPARITY
    CHECK(c.left.width == 640);
  }

  SECTION("bad files name the file and the problem") {
    const std::string m3 =
        "!!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n  data: [500., 0., "
        "320., 0., 500., 240., 0., 0., 1.]\n";
    const std::string r =
        "R: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n  data: [1., 0., "
        "0., 0., 1., 0., 0., 0., 1.]\n";
    auto t = [](const char* data) {
      return std::string("T: !!opencv-matrix\n  rows: 3\n  cols: 1\n  dt: d\n  data: [") + data +
             "]\n";
    };
    const struct {
      const char* name;
      std::string text;
      const char* message;
    } cases[] = {
        {"missing.yml", "%YAML:1.0\nM1: " + m3 + "M2: " + m3 + r, "missing key 'T'"},
        {"size.yml",
         "%YAML:1.0\nM1: !!opencv-matrix\n  rows: 2\n  cols: 3\n  dt: d\n  data: [1., "
         "0., 1., 0., 1., 1.]\nM2: " +
             m3 + r + t("-0.005, 0., 0."),
         "'M1' must be a 3x3 matrix (is 2x3)"},
        {"baseline.yml", "%YAML:1.0\nM1: " + m3 + "M2: " + m3 + r + t("0.005, 0., 0."),
         "baseline must be positive"},
        {"vertical.yml", "%YAML:1.0\nM1: " + m3 + "M2: " + m3 + r + t("-0.001, 0.005, 0."),
         "vertical rig"},
        {"zero.json", "{\"fx\": 700, \"cx\": 320, \"cy\": 240, \"baseline\": 0}",
         "baseline must be positive"},
        {"focal.json", "{\"fx\": -700, \"cx\": 320, \"cy\": 240, \"baseline\": 0.005}",
         "focal lengths must be positive"},
        {"unit.json",
         "{\"fx\": 700, \"cx\": 320, \"cy\": 240, \"baseline\": 5, "
         "\"translation_unit\": \"inch\"}",
         "translation_unit must be m, cm or mm"},
        {"empty.yml", "%YAML:1.0\nfoo: 1\n", "holds no stereo calibration"},
        {"broken.yml", "%YAML:1.0\nM1: [1, 2\n", "is not an OpenCV YAML / XML / JSON file"},
    };
    for (const auto& c : cases) {
      const auto file = write(dir / c.name, c.text);
      INFO(c.name);
      try {
        stereo::read_stereo_calibration({file}, stereo::ImageState::automatic, size);
        FAIL("accepted " << c.name);
      } catch (const io::IoError& e) {
        const std::string what = e.what();
        CHECK_THAT(what, Catch::Contains(c.name) && Catch::Contains(c.message));
        CHECK(what.find('\n') == std::string::npos);
      }
    }
    CHECK_THROWS_AS(stereo::read_stereo_calibration({dir / "nope.yml"}), io::IoError);
    io::CameraInfo no_baseline{500, 500, 320, 240, 640, 480};
    CHECK_THROWS_WITH(stereo::calibration_from_camera(no_baseline, "data/camera.json"),
                      Catch::Contains("data/camera.json") && Catch::Contains("baseline_m"));
  }
  fs::remove_all(dir);
}
