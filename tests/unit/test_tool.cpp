// The tool half: the kinematic chain against hand-computed poses, the model and kinematics
// files (one clear line per error), the synthetic grasper's chain against its rendering, the
// silhouette likelihood, and the particle filter (convergence, unobserved frames, determinism).
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>

#include "semsuper/io/dataset.h"
#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"
#include "semsuper/io/json.h"
#include "semsuper/synth/synth.h"
#include "semsuper/tool/kinematics.h"
#include "semsuper/tool/particle_filter.h"
#include "semsuper/tool/tool_model.h"
#include "semsuper/tool/tool_surface.h"

using namespace semsuper;
namespace fs = std::filesystem;
using Eigen::Vector3d;

namespace {

constexpr double kPi = std::numbers::pi;

fs::path temp_dir(const char* name) {
  const auto d = fs::temp_directory_path() / (std::string("semsuper-tool-") + name + "-" +
                                              std::to_string(std::random_device{}()));
  fs::create_directories(d);
  return d;
}

// A revolute joint about z at (0.1, 0, 0); a prismatic one along its x after a quarter turn; a
// fixed modified-DH frame; a mimic joint undoing the first rotation.
const char* kChain = R"(name: hand
tip: {joint: c, xyz: [0, 0, 0.01]}
joints:
  - {name: a, type: revolute, origin: {xyz: [0.1, 0, 0]}, axis: [0, 0, 1], limits: [-2, 2]}
  - {name: b, type: prismatic, parent: a, origin: {rpy: [0, 0, 1.5707963267948966]},
     axis: [1, 0, 0], limits: [0, 0.1]}
  - {name: c, type: fixed, parent: b, dh: {a: 0.05, alpha: 1.5707963267948966, d: 0.02}}
  - {name: d, type: revolute, parent: a, mimic: a, multiplier: -1}
)";

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const io::IoError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string with(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  REQUIRE(at != std::string::npos);
  return text.replace(at, from.size(), to);
}

std::vector<std::uint8_t> tool_mask_of(const synth::SynthFrame& f) {
  std::vector<std::uint8_t> m(f.labels.size());
  for (std::size_t i = 0; i < m.size(); ++i) m[i] = f.labels[i] == synth::kTool;
  return m;
}

std::vector<Eigen::Isometry3d> in_camera(const std::vector<Eigen::Isometry3d>& fk,
                                         const Eigen::Isometry3d& T) {
  std::vector<Eigen::Isometry3d> out;
  for (const auto& t : fk) out.push_back(T * t);
  return out;
}

struct Recording {
  synth::SynthParams params;
  fs::path dir;
  tool::Kinematics kin;
  io::CameraInfo camera;
};

Recording tiny_recording(const char* name, std::uint32_t frames, bool leaves = false) {
  Recording r;
  r.params = synth::preset("tiny");
  r.params.frames = frames;
  r.params.width = 320;
  r.params.height = 240;
  r.params.tool_leaves = leaves;
  r.dir = temp_dir(name);
  synth::write_dataset(r.params, r.dir);
  r.kin = *tool::read_dataset_kinematics(r.dir);
  r.camera = io::read_camera_file(r.dir / "camera.json");
  return r;
}

}  // namespace

TEST_CASE("tool: forward kinematics of a hand-made chain match hand-computed poses", "[tool]") {
  const auto m = tool::parse_tool_model(kChain, "hand.yaml");
  REQUIRE(m.actuated_names() == std::vector<std::string>{"a", "b"});
  const auto T = tool::forward_kinematics(m, {kPi / 2, 0.03});
  // a: at (0.1, 0, 0), x turned onto y.
  CHECK((T[0].translation() - Vector3d(0.1, 0, 0)).norm() < 1e-12);
  CHECK((T[0].linear() * Vector3d::UnitX() - Vector3d::UnitY()).norm() < 1e-12);
  // b: a half turn in all about z, then 3 cm along its x (world -x).
  CHECK((T[1].translation() - Vector3d(0.07, 0, 0)).norm() < 1e-12);
  CHECK((T[1].linear() * Vector3d::UnitX() + Vector3d::UnitX()).norm() < 1e-12);
  // c: Rx(90) Tx(0.05) Tz(0.02) in b: (0.05, -0.02, 0) in b, (-0.05, 0.02, 0) in the world.
  CHECK((T[2].translation() - Vector3d(0.02, 0.02, 0)).norm() < 1e-12);
  CHECK((T[2].linear() * Vector3d::UnitZ() - Vector3d::UnitY()).norm() < 1e-12);
  // The tip 1 cm along c's z (world y).
  CHECK((tool::tip_position(m, T) - Vector3d(0.02, 0.03, 0)).norm() < 1e-12);
  // d mimics a with multiplier -1: back to the base's orientation.
  CHECK((T[3].linear() - Eigen::Matrix3d::Identity()).norm() < 1e-12);
  CHECK_THROWS_AS(tool::forward_kinematics(m, {0.0}), std::invalid_argument);
}

TEST_CASE("tool: the shipped models parse, and the synthetic grasper's file is what synth writes",
          "[tool]") {
  const fs::path models = SEMSUPER_TOOL_MODELS_DIR;
  const auto lnd = tool::read_tool_model(models / "dvrk_lnd.yaml");
  REQUIRE(lnd.actuated_names() == std::vector<std::string>{"outer_yaw", "outer_pitch",
                                                           "outer_insertion", "outer_roll",
                                                           "wrist_pitch", "wrist_yaw", "jaw"});
  // The roll frame sits on the insertion axis at insertion - 0.4318 + 0.4162 from the RCM, and
  // rolling or bending the wrist does not move it.
  const auto T = tool::forward_kinematics(lnd, {0.2, -0.3, 0.15, 0, 0, 0, 0.5});
  const auto T2 = tool::forward_kinematics(lnd, {0.2, -0.3, 0.15, 1.0, 0.7, -0.4, 0.5});
  CHECK(std::abs(T[3].translation().norm() - std::abs(0.15 - 0.4318 + 0.4162)) < 1e-12);
  CHECK((T[3].translation() - T2[3].translation()).norm() < 1e-12);
  // The tip is 10.2 mm from the wrist yaw axis and 9.1 mm + more from the pitch axis.
  CHECK(std::abs((tool::tip_position(lnd, T2) - T2[5].translation()).norm() - 0.0102) < 1e-12);
  CHECK(std::abs((T2[5].translation() - T2[4].translation()).norm() - 0.0091) < 1e-12);

  const synth::SceneGenerator gen(synth::preset("lab"));
  CHECK(io::read_file(models / "synth_grasper.yaml") == gen.tool_model_yaml());
}

TEST_CASE("tool: bad model and kinematics files are one line naming the file", "[tool]") {
  const auto dir = temp_dir("bad");
  const auto model_error = [&](const std::string& text) {
    const auto f = dir / "tool.yaml";
    io::write_text_file(f, text);
    return error_of([&] { tool::read_tool_model(f); });
  };
  const std::vector<std::pair<std::string, std::string>> models = {
      {with(kChain, "type: revolute", "type: spherical"), "unknown type 'spherical'"},
      {with(kChain, "parent: a, origin", "parent: q, origin"), "parent 'q'"},
      {with(kChain, "tip: {joint: c, xyz: [0, 0, 0.01]}", ""), "'tip'"},
      {with(kChain, "[0.1, 0, 0]", "[0.1, zero, 0]"), "must be a number"},
      {with(kChain, "limits: [-2, 2]", "limits: [2, -2]"), "lower limit above upper"},
      {with(kChain, "mimic: a", "mimic: c"), "must be a moving joint"},
      {with(kChain, "axis: [0, 0, 1]", "axis: [0, 0]"), "list of 3 numbers"},
      {with(kChain, "name: hand", "name: [hand"), "tool.yaml: line"},
      {std::string(kChain) + "colour: red\n", "unknown key 'colour'"}};
  for (const auto& [text, want] : models) {
    const std::string e = model_error(text);
    INFO(e);
    CHECK(e.find("tool.yaml") != std::string::npos);
    CHECK(e.find(want) != std::string::npos);
    CHECK(e.find('\n') == std::string::npos);
  }
  const auto m = tool::parse_tool_model(kChain, "hand.yaml");
  const auto csv_error = [&](const std::string& text) {
    const auto f = dir / "joints.csv";
    io::write_text_file(f, text);
    return error_of([&] { tool::read_joint_readings(f, m); });
  };
  const std::vector<std::pair<std::string, std::string>> csvs = {
      {"frame,a,b\n0,0.1,0.02\n1,0.1,x\n", "line 3: joint 'b': 'x' is not a number"},
      {"frame,a,e\n0,0.1,0.02\n", "column 'e' is not a joint"},
      {"frame,a\n0,0.1\n", "no column for joint 'b'"},
      {"a,b\n0.1,0.02\n", "no 'frame' column"},
      {"frame,a,b\n0,0.1,0.5\n", "outside its limits"},
      {"frame,a,b\n0,0.1,0.02\n0,0.1,0.02\n", "frame 0 appears twice"},
      {"frame,a,b\n0,0.1\n", "2 values, the header has 3"},
      {"", "empty"}};
  for (const auto& [text, want] : csvs) {
    const std::string e = csv_error(text);
    INFO(e);
    CHECK(e.find("joints.csv") != std::string::npos);
    CHECK(e.find(want) != std::string::npos);
    CHECK(e.find('\n') == std::string::npos);
  }
  const auto he = dir / "hand_eye.json";
  io::write_text_file(he, R"({"T_camera_base": [[1,0,0,0],[0,2,0,0],[0,0,1,0],[0,0,0,1]]})");
  CHECK(error_of([&] { tool::read_hand_eye(he); })
            .find("hand_eye.json: T_camera_base: the "
                  "rotation is not orthonormal") != std::string::npos);
  io::write_text_file(he, R"({"T_camera_base": [[1,0,0,0],[0,1,0,0],[0,0,1,0]]})");
  CHECK(error_of([&] {
          tool::read_hand_eye(he);
        }).find("hand_eye.json: T_camera_base must have 4 rows") != std::string::npos);
  // A dataset with readings but no model names the folder.
  fs::create_directories(dir / "ds" / "kinematics");
  io::write_text_file(dir / "ds" / "kinematics" / "joints.csv", "frame,a,b\n0,0,0\n");
  CHECK(error_of([&] { tool::read_dataset_kinematics(dir / "ds"); }).find("no tool model") !=
        std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("tool: the synthetic grasper's chain places the rendered grasper", "[tool]") {
  for (const bool leaves : {false, true}) {
    auto p = synth::preset("tiny");
    p.width = 320;
    p.height = 240;
    p.frames = 30;
    p.tool_leaves = leaves;
    const synth::SceneGenerator gen(p);
    const auto model = tool::parse_tool_model(gen.tool_model_yaml(), "synth");
    const auto Tm = gen.T_camera_base();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) T.matrix()(r, c) = Tm[static_cast<std::size_t>(r * 4 + c)];
    const auto cam = gen.camera();
    std::size_t in_view = 0, out_of_view = 0;
    for (std::uint32_t k = 0; k < p.frames; k += 3) {
      const auto fk = tool::forward_kinematics(model, gen.tool_joints(k));
      const Vector3d tip = T * tool::tip_position(model, fk);
      const auto want = gen.tool_tip_camera(k);
      CHECK((tip - Vector3d(want[0], want[1], want[2])).norm() < 1e-6);
      // The chain's silhouette is the rendered tool class.
      const auto f = gen.render(k);
      const auto mask = tool_mask_of(f);
      const auto sil = tool::rasterise_silhouette(model, in_camera(fk, T), cam);
      std::size_t both = 0, either = 0, seen = 0;
      for (std::size_t i = 0; i < mask.size(); ++i) {
        both += mask[i] && sil[i];
        either += mask[i] || sil[i];
        seen += mask[i];
      }
      if (seen == 0) {
        ++out_of_view;
        CHECK(either == 0);
        continue;
      }
      ++in_view;
      INFO("frame " << k << " IoU " << static_cast<double>(both) / static_cast<double>(either));
      // The rendered tool is occluded by the band at the grasp in places.
      CHECK(static_cast<double>(both) / static_cast<double>(either) > 0.9);
    }
    CHECK(in_view > 0);
    CHECK((out_of_view > 0) == leaves);
  }
}

TEST_CASE("tool: the likelihood prefers the true pose", "[tool]") {
  auto p = synth::preset("tiny");
  p.width = 320;
  p.height = 240;
  const synth::SceneGenerator gen(p);
  const auto model = tool::parse_tool_model(gen.tool_model_yaml(), "synth");
  const auto Tm = gen.T_camera_base();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = Tm[static_cast<std::size_t>(r * 4 + c)];
  const auto cam = gen.camera();
  tool::ToolFilterParams fp;
  for (const std::uint32_t k : {3u, 11u}) {
    const auto f = gen.render(k);
    const auto obs =
        tool::prepare_observation(p.width, p.height, tool_mask_of(f), f.depth_m, fp.truncation_px);
    const auto fk = tool::forward_kinematics(model, gen.tool_joints(k));
    const auto truth = in_camera(fk, T);
    const Vector3d pivot = T * tool::tip_position(model, fk);
    const auto c0 = tool::pose_cost(model, truth, cam, obs, fp);
    CHECK(c0.contour_samples > 50);
    CHECK(c0.depth_samples > 10);
    CHECK(c0.silhouette_px < 1.0);
    CHECK(c0.depth_mm < 0.6);
    // 1 mm or 1 degree off along every axis costs more; so does 5 mm and 3 degrees.
    for (int axis = 0; axis < 6; ++axis)
      for (const double size : {1.0, 5.0}) {
        for (const double sign : {-1.0, 1.0}) {
          tool::Correction x = tool::Correction::Zero();
          x(axis) = sign * size * (axis < 3 ? (size > 1 ? 0.6 : 1.0) * kPi / 180 : 0.001);
          std::vector<Eigen::Isometry3d> off;
          for (const auto& t : truth) off.push_back(tool::apply_correction(x, pivot, t));
          const auto c = tool::pose_cost(model, off, cam, obs, fp);
          INFO("frame " << k << " axis " << axis << " size " << size * sign << ": "
                        << c.log_likelihood(fp) << " vs " << c0.log_likelihood(fp));
          CHECK(c.log_likelihood(fp) < c0.log_likelihood(fp));
        }
      }
  }
}

TEST_CASE("tool: the filter converges from the corrupted kinematics on a short sequence",
          "[tool]") {
  const auto rec = tiny_recording("converge", 16);
  const auto& k = rec.kin;
  const auto ds = io::Dataset::open(rec.dir);
  const auto gt = tool::read_tool_track(rec.dir / "ground_truth" / "tools.json");
  tool::ToolFilterParams fp;
  tool::ToolParticleFilter filter(k.model, rec.camera, fp);
  double raw_sum = 0, filtered_sum = 0;
  int scored = 0;
  for (std::size_t i = 0; i < ds.frame_count(); ++i) {
    const auto frame = ds.load(i);
    std::vector<std::uint8_t> mask(frame.labels.size());
    for (std::size_t j = 0; j < mask.size(); ++j) mask[j] = frame.labels[j] == synth::kTool;
    const auto row = k.readings.row(frame.id);
    REQUIRE(row >= 0);
    const auto u = filter.update(k.readings.values[static_cast<std::size_t>(row)], k.T_camera_base,
                                 mask, frame.depth_m);
    CHECK(u.observed);
    const Vector3d truth = gt.frames[i].estimates.at("truth").tip_camera_m;
    const double raw = 1000 * (u.raw.tip_camera_m - truth).norm();
    const double filtered = 1000 * (u.filtered.tip_camera_m - truth).norm();
    CHECK(raw > 5.0);  // the corruption: 5 mm and 3 degrees of hand-eye, 1 mm drift
    if (i >= 6) {      // after a few frames
      raw_sum += raw;
      filtered_sum += filtered;
      ++scored;
    }
  }
  INFO("raw " << raw_sum / scored << " mm, filtered " << filtered_sum / scored << " mm");
  CHECK(filtered_sum / scored < 1.5);
  CHECK(filtered_sum / scored < 0.25 * raw_sum / scored);
  fs::remove_all(rec.dir);
}

TEST_CASE("tool: a frame without tool pixels keeps the prediction", "[tool]") {
  const auto rec = tiny_recording("unobserved", 6);
  const auto ds = io::Dataset::open(rec.dir);
  tool::ToolFilterParams fp;
  fp.walk_rotation_deg = 0;  // no random walk: the prediction is the last estimate exactly
  fp.walk_translation_mm = 0;
  fp.particles = 100;
  tool::ToolParticleFilter filter(rec.kin.model, rec.camera, fp);
  tool::ToolFilterUpdate last;
  for (std::size_t i = 0; i < 4; ++i) {
    const auto frame = ds.load(i);
    std::vector<std::uint8_t> mask(frame.labels.size());
    for (std::size_t j = 0; j < mask.size(); ++j) mask[j] = frame.labels[j] == synth::kTool;
    last = filter.update(rec.kin.readings.values[i], rec.kin.T_camera_base, mask, frame.depth_m);
  }
  const auto before = filter.particles();
  const std::vector<std::uint8_t> none(std::size_t{rec.camera.width} * rec.camera.height, 0);
  const auto u = filter.update(rec.kin.readings.values[4], rec.kin.T_camera_base, none, {});
  CHECK_FALSE(u.observed);
  CHECK(filter.particles() == before);  // no weighing, no resampling
  // The estimate is the mean of the last posterior's particles (equal weights after resampling),
  // close to the last estimate, and it follows the kinematics with that correction.
  tool::Correction mean = tool::Correction::Zero();
  for (const auto& x : before) mean += x / static_cast<double>(before.size());
  CHECK((u.correction - mean).norm() < 1e-12);
  CHECK((u.correction - last.correction).head<3>().norm() < 0.2 * kPi / 180);
  CHECK((u.correction - last.correction).tail<3>().norm() < 0.0005);
  const Vector3d moved = u.raw.tip_camera_m - last.raw.tip_camera_m;
  CHECK((u.filtered.tip_camera_m - last.filtered.tip_camera_m - moved).norm() < 0.0005);
  fs::remove_all(rec.dir);
}

TEST_CASE("tool: the filter is deterministic for a seed", "[tool]") {
  const auto rec = tiny_recording("seed", 3);
  const auto ds = io::Dataset::open(rec.dir);
  auto run = [&](std::uint64_t seed) {
    tool::ToolFilterParams fp;
    fp.seed = seed;
    fp.particles = 100;
    tool::ToolParticleFilter filter(rec.kin.model, rec.camera, fp);
    std::vector<tool::Correction> out;
    for (std::size_t i = 0; i < ds.frame_count(); ++i) {
      const auto frame = ds.load(i);
      std::vector<std::uint8_t> mask(frame.labels.size());
      for (std::size_t j = 0; j < mask.size(); ++j) mask[j] = frame.labels[j] == synth::kTool;
      out.push_back(
          filter.update(rec.kin.readings.values[i], rec.kin.T_camera_base, mask, frame.depth_m)
              .correction);
    }
    return out;
  };
  const auto a = run(7), b = run(7), c = run(8);
  CHECK(a == b);
  CHECK(a != c);
  fs::remove_all(rec.dir);
}

TEST_CASE("tool: tools.json round-trips", "[tool]") {
  const auto m = tool::parse_tool_model(kChain, "hand.yaml");
  tool::ToolTrack t;
  t.tool = m.name;
  t.joint_names = {"a", "b", "c", "d"};
  t.fx = t.fy = 500;
  t.cx = 320;
  t.cy = 240;
  t.width = 640;
  t.height = 480;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Vector3d(0.01, -0.02, 0.1);
  tool::ToolFrame f;
  f.frame = 12;
  f.tool_pixels = 345;
  f.observed = true;
  f.spread_mm = 0.25;
  f.estimates["filtered"] = tool::tool_pose(m, {0.3, 0.02}, T, 500, 500, 320, 240);
  f.joint_bias_rad["a"] = -0.0125;
  t.frames.push_back(f);
  const auto dir = temp_dir("json");
  tool::write_tool_track(dir / "tools.json", t);
  const auto r = tool::read_tool_track(dir / "tools.json");
  REQUIRE(r.frames.size() == 1);
  CHECK(r.frames[0].frame == 12);
  CHECK(r.frames[0].tool_pixels == 345);
  const auto& e = r.frames[0].estimates.at("filtered");
  CHECK((e.tip_camera_m - f.estimates["filtered"].tip_camera_m).norm() < 1e-12);
  CHECK((e.tip_px - f.estimates["filtered"].tip_px).norm() < 1e-9);
  CHECK(e.T_camera_joint.size() == 4);
  REQUIRE(r.frames[0].joint_bias_rad.size() == 1);
  CHECK(r.frames[0].joint_bias_rad.at("a") == Approx(-0.0125));
  io::write_text_file(dir / "bad.json",
                      R"({"format": "semsuper-tools", "frames": [{"frame": 1}]})");
  CHECK(error_of([&] { tool::read_tool_track(dir / "bad.json"); }).find("bad.json") !=
        std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("tool: the filter keeps the prediction while the tool is out of view and recovers",
          "[tool]") {
  const auto rec = tiny_recording("leaves", 40, true);
  const auto ds = io::Dataset::open(rec.dir);
  const auto gt = tool::read_tool_track(rec.dir / "ground_truth" / "tools.json");
  tool::ToolFilterParams fp;
  tool::ToolParticleFilter filter(rec.kin.model, rec.camera, fp);
  std::size_t away = 0, back = 0;
  double back_mm = 0;
  bool was_away = false;
  for (std::size_t i = 0; i < ds.frame_count(); ++i) {
    const auto frame = ds.load(i);
    std::vector<std::uint8_t> mask(frame.labels.size());
    for (std::size_t j = 0; j < mask.size(); ++j) mask[j] = frame.labels[j] == synth::kTool;
    const auto u =
        filter.update(rec.kin.readings.values[i], rec.kin.T_camera_base, mask, frame.depth_m);
    const bool visible = gt.frames[i].tool_pixels > 0;
    if (!visible) {
      ++away;
      was_away = true;
      CHECK_FALSE(u.observed);
      continue;
    }
    if (was_away && back < 6) {  // the first frames after it returned
      back_mm +=
          1000 * (u.filtered.tip_camera_m - gt.frames[i].estimates.at("truth").tip_camera_m).norm();
      ++back;
    }
  }
  REQUIRE(away >= 3);
  REQUIRE(back == 6);
  INFO("after return " << back_mm / 6 << " mm");
  CHECK(back_mm / 6 < 1.5);
  fs::remove_all(rec.dir);
}

TEST_CASE("tool: the sampled surface draws the silhouette, and the exclusion mask grows it",
          "[tool]") {
  auto p = synth::preset("tiny");
  p.width = 320;
  p.height = 240;
  const synth::SceneGenerator gen(p);
  const auto model = tool::parse_tool_model(gen.tool_model_yaml(), "synth");
  const auto Tm = gen.T_camera_base();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = Tm[static_cast<std::size_t>(r * 4 + c)];
  const auto cam = gen.camera();
  const auto pose = in_camera(tool::forward_kinematics(model, gen.tool_joints(5)), T);
  const auto sil = tool::rasterise_silhouette(model, pose, cam);
  const std::size_t W = cam.width, H = cam.height;
  const std::size_t sil_pixels = std::count(sil.begin(), sil.end(), std::uint8_t{1});
  REQUIRE(sil_pixels > 200);
  // About a pixel apart at the tool's depth (~0.12 m at fx ~ 385 here).
  tool::SurfaceSampling sampling;
  sampling.spacing_m = 0.12 / cam.fx;
  const auto samples = tool::sample_tool_surface(model, pose, sampling);
  REQUIRE(samples.size() > 1000);
  std::vector<std::uint8_t> hit(W * H, 0);
  std::size_t outside = 0;
  for (const auto& q : samples) {
    CHECK(std::abs(q.normal.norm() - 1) < 1e-9);
    CHECK(q.radius_m == Approx(0.8 * sampling.spacing_m));
    const auto& x = q.position_m;
    const long u = std::lround(cam.fx * x.x() / x.z() + cam.cx);
    const long v = std::lround(cam.fy * x.y() / x.z() + cam.cy);
    if (u < 0 || v < 0 || u >= static_cast<long>(W) || v >= static_cast<long>(H)) continue;
    const std::size_t i = static_cast<std::size_t>(v) * W + static_cast<std::size_t>(u);
    hit[i] = 1;
    // On the silhouette or within a pixel of it.
    bool near = false;
    for (long dv = -1; dv <= 1 && !near; ++dv)
      for (long du = -1; du <= 1 && !near; ++du) {
        const long uu = u + du, vv = v + dv;
        near = uu >= 0 && vv >= 0 && uu < static_cast<long>(W) && vv < static_cast<long>(H) &&
               sil[static_cast<std::size_t>(vv) * W + static_cast<std::size_t>(uu)];
      }
    outside += !near;
  }
  CHECK(outside == 0);
  // Every silhouette pixel has a sample within a pixel: the discs leave no hole.
  std::size_t covered = 0;
  for (std::size_t v = 1; v + 1 < H; ++v)
    for (std::size_t u = 1; u + 1 < W; ++u) {
      if (!sil[v * W + u]) continue;
      bool any = false;
      for (std::size_t dv = 0; dv < 3 && !any; ++dv)
        for (std::size_t du = 0; du < 3 && !any; ++du) any = hit[(v + dv - 1) * W + u + du - 1];
      covered += any;
    }
  INFO(covered << " of " << sil_pixels << " silhouette pixels covered");
  CHECK(static_cast<double>(covered) > 0.98 * static_cast<double>(sil_pixels));
  // Outward normals: a shaft sample's normal points away from the shaft's axis.
  const auto& shaft = model.joints[static_cast<std::size_t>(model.find("roll"))];
  const Eigen::Isometry3d& Ts = pose[static_cast<std::size_t>(model.find("roll"))];
  const Vector3d a = Ts * shaft.geometry[0].from, b = Ts * shaft.geometry[0].to;
  std::size_t side = 0;
  for (const auto& q : samples) {
    const Vector3d d = (b - a).normalized();
    const Vector3d off = (q.position_m - a) - d * d.dot(q.position_m - a);
    const double t = d.dot(q.position_m - a) / (b - a).norm();
    if (t < 0.01 || t > 0.99 || std::abs(off.norm() - shaft.geometry[0].radius_m) > 1e-9) continue;
    ++side;
    CHECK(q.normal.dot(off.normalized()) > 0.999);
  }
  CHECK(side > 500);
  // A cap on the count raises the spacing.
  tool::SurfaceSampling few = sampling;
  few.max_samples = 2000;
  const auto capped = tool::sample_tool_surface(model, pose, few);
  CHECK(capped.size() <= 2200);
  CHECK(capped.size() > 1000);
  CHECK(capped.front().radius_m > sampling.spacing_m);

  // The exclusion mask: the silhouette without growth, and grown by a disc of the radius given.
  CHECK(tool::tool_exclusion_mask(model, pose, cam, 0) == sil);
  const auto grown = tool::tool_exclusion_mask(model, pose, cam, 4);
  std::size_t added = 0;
  for (std::size_t v = 0; v < H; ++v)
    for (std::size_t u = 0; u < W; ++u) {
      const std::size_t i = v * W + u;
      if (sil[i]) CHECK(grown[i]);
      if (!grown[i] || sil[i]) continue;
      ++added;
      double nearest = 1e9;
      for (std::size_t vv = (v > 5 ? v - 5 : 0); vv < std::min(H, v + 6); ++vv)
        for (std::size_t uu = (u > 5 ? u - 5 : 0); uu < std::min(W, u + 6); ++uu)
          if (sil[vv * W + uu])
            nearest =
                std::min(nearest, std::hypot(static_cast<double>(uu) - static_cast<double>(u),
                                             static_cast<double>(vv) - static_cast<double>(v)));
      CHECK(nearest <= 4.25);  // a disc of 4 px, OpenCV's ellipse a little beyond on diagonals
    }
  // A 4 px band around the outline: several pixels per outline pixel.
  CHECK(added > 2 * static_cast<std::size_t>(std::sqrt(static_cast<double>(sil_pixels))));
}

TEST_CASE("tool: the filter recovers a known joint bias", "[tool]") {
  // A fixed 6 cm shaft and a 4 cm link on a revolute elbow about the view axis, 10 cm in front
  // of the camera: the link's silhouette shows the elbow's angle (10 degrees: 7 mm, 21 px at the
  // link's end). Masks from the true angles; the readings 10 degrees low; exact hand-eye.
  const auto model = tool::parse_tool_model(R"(name: arm
tip: {joint: elbow, xyz: [0.04, 0, 0]}
joints:
  - name: shaft
    type: fixed
    geometry: [{type: cylinder, from: [-0.06, 0, 0], to: [0, 0, 0], radius: 0.003}]
  - name: elbow
    type: revolute
    parent: shaft
    axis: [0, 0, 1]
    limits: [-1, 1]
    geometry: [{type: cylinder, from: [0, 0, 0], to: [0.04, 0, 0], radius: 0.003}]
)",
                                            "arm.yaml");
  io::CameraInfo cam;
  cam.fx = cam.fy = 300;
  cam.cx = 160;
  cam.cy = 120;
  cam.width = 320;
  cam.height = 240;
  Eigen::Isometry3d T_camera_base = Eigen::Isometry3d::Identity();
  T_camera_base.translation() = Vector3d(-0.01, 0, 0.1);
  constexpr double kBias = 10 * kPi / 180;
  auto run = [&](bool biases) {
    tool::ToolFilterParams fp;
    if (biases) {
      fp.bias_joints = {"elbow"};
      fp.bias_init_deg = 6;
      fp.bias_prior_deg = 20;
    }
    tool::ToolParticleFilter filter(model, cam, fp);
    std::vector<double> bias;
    double tip_px = 0;
    for (int k = 0; k < 8; ++k) {
      const double angle = 0.3 * std::sin(0.4 * k);
      const auto truth = in_camera(tool::forward_kinematics(model, {angle}), T_camera_base);
      const auto mask = tool::rasterise_silhouette(model, truth, cam);
      const auto u = filter.update({angle - kBias}, T_camera_base, mask, {});
      CHECK(u.observed);
      CHECK(u.joint_bias_rad.size() == (biases ? 1u : 0u));
      bias = u.joint_bias_rad;
      if (k >= 4) {  // the image-plane error (no depth here: the distance is loosely held)
        const Vector3d tip = truth[1] * Vector3d(0.04, 0, 0);
        const Eigen::Vector2d px(cam.fx * tip.x() / tip.z() + cam.cx,
                                 cam.fy * tip.y() / tip.z() + cam.cy);
        tip_px += (u.filtered.tip_px - px).norm() / 4;
      }
    }
    return std::make_pair(bias, tip_px);
  };
  const auto [bias, with_px] = run(true);
  const auto [none, without_px] = run(false);
  REQUIRE(bias.size() == 1);
  INFO("elbow bias " << bias[0] * 180 / kPi << " deg; tip " << with_px << " px with, " << without_px
                     << " px without");
  // The readings are 10 degrees low: the bias that undoes them is +10.
  CHECK(std::abs(bias[0] - kBias) < 2 * kPi / 180);
  CHECK(with_px < 3.0);
  CHECK(with_px < 0.5 * without_px);
  // A joint the model does not have, one without readings (fixed, mimic) or a prismatic one is
  // refused.
  tool::ToolFilterParams bad;
  for (const char* name : {"wrist", "shaft"}) {
    bad.bias_joints = {name};
    CHECK_THROWS_AS(tool::ToolParticleFilter(model, cam, bad), std::invalid_argument);
  }
  const auto chain = tool::parse_tool_model(kChain, "hand.yaml");
  for (const char* name : {"b", "d"}) {  // prismatic, mimic
    bad.bias_joints = {name};
    CHECK_THROWS_AS(tool::ToolParticleFilter(chain, cam, bad), std::invalid_argument);
  }
  bad.bias_joints = {"a", "a"};
  CHECK_THROWS_AS(tool::ToolParticleFilter(chain, cam, bad), std::invalid_argument);
}
