// The optical-flow term: flow_terms against its CPU reference and its Jacobian against central
// differences; the tracker follows a texture sliding along a plane (invisible to point-to-plane
// ICP) with the term and not without it; a blank frame is reported and tracking goes on; a frame
// whose warm start loses every ICP pair solves again from identity.
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include <bit>
#include <cmath>
#include <random>
#include <tuple>

#include "gpu_test_support.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/flow_terms.h"
#include "semsuper/tracker/fusion_index_map.h"
#include "semsuper/tracker/partial_sums.h"
#include "semsuper/tracker/tracker.h"
#include "surfel_scene.h"

using namespace semsuper;
using namespace semsuper::tracker;
using namespace semsuper::test;

namespace {

// A flow map for a scene: every pixel a surfel projects to gets that surfel's depth and a smooth
// flow; every 7th pixel is invalid and every 11th has a depth that hides the surfel (occluded).
std::vector<glm::vec4> flow_map_of(const Scene& s) {
  const auto index = fusion_index_map_reference(s.cam, s.surfels.positions);
  std::vector<glm::vec4> map(index.size(), glm::vec4(0.0f));
  for (std::size_t i = 0; i < index.size(); ++i) {
    if (index[i] == kNoSurfel) continue;
    const float x = static_cast<float>(i % s.cam.width), y = static_cast<float>(i / s.cam.width);
    const float z = s.surfels.positions[index[i]].z;
    map[i] = glm::vec4(1.5f + 0.01f * x, -0.8f + 0.02f * y, i % 11 == 0 ? 1.2f * z : z,
                       i % 7 == 0 ? 0.0f : 1.0f);
  }
  return map;
}

}  // namespace

TEST_CASE("flow_terms (and flow_terms_many) match the reference", "[kernel][flow]") {
  auto& ctx = test::gpu();
  for (const bool many : {false, true}) {
    CAPTURE(many);
    const Scene s = many ? test::with_node_copies(make_scene(160, 8)) : make_scene(160, 8);
    REQUIRE((!many || s.nodes.size() > 1024));
    Device d(ctx, s);
    const auto map = flow_map_of(s);
    engine::Image mi(ctx, s.cam.width, s.cam.height, engine::ImageFormat::rgba32f);
    mi.upload<glm::vec4>(map);
    const FlowTermsKernel k(ctx);
    const FlowSettings st{1.3f, 2.0f, 0.02f};
    for (std::uint32_t stride : {1u, 5u}) {
      CAPTURE(stride);
      const auto n =
          FlowTermsKernel::sample_count(static_cast<std::uint32_t>(s.surfels.size()), stride);
      engine::TypedBuffer<float> rows(ctx, std::size_t{2} * n * kIcpRowFloats),
          partials(ctx, 2 * k.group_count(n));
      engine::Recorder rec(ctx);
      rec.begin();
      k.record(rec, s.cam, d.view(), d.tables(kGlobal), mi, stride, st, rows.buffer(),
               partials.buffer());
      rec.submit_and_wait();
      const auto ref = flow_terms_reference(s.cam, kGlobal, s.nodes, s.surfels, map, stride, st);
      const std::size_t valid = compare_rows(rows.download(), ref.rows, 2 * n, 5e-5f);
      CHECK(valid > n / 2);  // most surfels have a target; the invalid and occluded pixels not
      CHECK(valid < 2 * n * 95 / 100);
      const auto part = partials.download();
      const auto sums = sum_rows(part, 2);  // cost, count per workgroup
      const double cost = sums[0], count = sums[1];
      CHECK(std::abs(count - ref.count) <= 2);
      CHECK(cost == Approx(ref.cost).epsilon(1e-3));
    }
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("flow_terms: the Jacobian equals central differences of the residual", "[flow]") {
  const Scene s = make_scene(64, 9);
  const auto map = flow_map_of(s);
  FlowSettings st;
  st.huber_px = 1e6f;  // no IRLS weight change under the perturbation
  const std::uint32_t stride = 97;
  const auto at = [&](const Rigid& g, const std::vector<GpuNode>& nodes) {
    return flow_terms_reference(s.cam, g, nodes, s.surfels, map, stride, st).rows;
  };
  const auto base = at(kGlobal, s.nodes);
  const float eps = 2e-5f;
  std::size_t checked = 0;
  double worst = 0;
  for (int c = 0; c < 3; ++c) {  // T_g translation: row[12 + c]
    Rigid plus = kGlobal, minus = kGlobal;
    plus.t[c] += eps;
    minus.t[c] -= eps;
    const auto rp = at(plus, s.nodes), rm = at(minus, s.nodes);
    for (std::size_t r = 0; r * kIcpRowFloats < base.size(); ++r) {
      const float* b = &base[r * kIcpRowFloats];
      if (b[1] == 0.0f || rp[r * kIcpRowFloats + 1] == 0.0f || rm[r * kIcpRowFloats + 1] == 0.0f)
        continue;
      const double fd = (rp[r * kIcpRowFloats] - rm[r * kIcpRowFloats]) / (2.0 * eps);
      worst = std::max(worst, std::abs(fd - b[12 + c]) / (std::abs(b[12 + c]) + 0.05));
      ++checked;
    }
  }
  // One node's translation b_j: row[20 + 8 k + c] of the rows naming it in slot k.
  const std::uint32_t j = s.surfels.node_ids[0][0];
  for (int c = 0; c < 3; ++c) {
    auto plus = s.nodes, minus = s.nodes;
    plus[j].b[c] += eps;
    minus[j].b[c] -= eps;
    const auto rp = at(kGlobal, plus), rm = at(kGlobal, minus);
    for (std::size_t r = 0; r * kIcpRowFloats < base.size(); ++r) {
      const float* b = &base[r * kIcpRowFloats];
      if (b[1] == 0.0f || rp[r * kIcpRowFloats + 1] == 0.0f) continue;
      for (int k = 0; k < 4; ++k) {
        if (std::bit_cast<std::uint32_t>(b[4 + k]) != j) continue;
        const double fd = (rp[r * kIcpRowFloats] - rm[r * kIcpRowFloats]) / (2.0 * eps);
        worst = std::max(worst,
                         std::abs(fd - b[20 + 8 * k + c]) / (std::abs(b[20 + 8 * k + c]) + 0.05));
        ++checked;
      }
    }
  }
  CHECK(checked > 30);
  CHECK(worst < 1e-2);  // float central differences of a function linear in the warped point
}

namespace {

// A fronto-parallel textured plane 10 cm away whose texture slides by `shift_px` along x: depth
// and normals are the same in every frame, so point-to-plane ICP sees no motion at all. The
// depth has 10 um of noise, fixed per pixel: on an exactly flat plane every disc covering a
// pixel ties in depth, the splat renderer's lowest-index rule then picks the disc up and to the
// left (flow.render_subsample 1); at 2 the centres are binned (point_splat: 4 surfels a rendered
// pixel, averaged), the rendering the tracker uses at DIS's level.
constexpr std::uint32_t kW = 160, kH = 120;
const CameraIntrinsics kCam{150.0f, 150.0f, 79.5f, 59.5f, kW, kH};

struct PlaneFrame {
  std::vector<float> depth, rgb;
};
PlaneFrame sliding_plane(float shift_px, bool blank = false) {
  PlaneFrame f;
  const std::size_t n = std::size_t{kW} * kH;
  f.depth.assign(n, 0.1f);
  std::uint32_t state = 12345;
  for (auto& z : f.depth) {
    state = state * 1664525u + 1013904223u;
    z += 1e-5f * (static_cast<float>(state >> 8) / 16777216.0f - 0.5f);
  }
  f.rgb.resize(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    const float x = static_cast<float>(i % kW) - shift_px, y = static_cast<float>(i / kW);
    const float t = blank ? 0.5f
                          : 0.5f + 0.18f * std::sin(0.37f * x + 0.11f * y) +
                                0.15f * std::cos(0.23f * y - 0.29f * x) +
                                0.1f * std::sin(0.71f * x) * std::cos(0.53f * y);
    for (int c = 0; c < 3; ++c) f.rgb[3 * i + c] = t;
  }
  return f;
}

// Tracks frames sliding 4 px each; returns the bound points' mean error in pixels after each.
std::vector<double> follow(const TrackerParams& params, int frames, int blank_frame = -1,
                           std::vector<FrameResult>* results = nullptr) {
  auto& ctx = test::gpu();
  Tracker tr(ctx, kCam, params);
  std::vector<glm::vec2> px;
  for (float y = 40; y <= 80; y += 20)
    for (float x = 50; x <= 110; x += 20) px.emplace_back(x, y);
  std::vector<std::int64_t> ids;
  std::vector<double> errors;
  for (int k = 0; k < frames; ++k) {
    const auto f = sliding_plane(4.0f * static_cast<float>(k), k == blank_frame);
    const auto r = tr.track({f.depth, f.rgb, {}, {}, {}, 0});
    if (results) results->push_back(r);
    if (k == 0) {
      ids = tr.bind(px, 0.005f);
      continue;
    }
    const auto at = tr.project(ids);
    double e = 0;
    for (std::size_t p = 0; p < px.size(); ++p)
      e += glm::length(*at[p] - (px[p] + glm::vec2(4.0f * static_cast<float>(k), 0.0f)));
    errors.push_back(e / static_cast<double>(px.size()));
  }
  return errors;
}

}  // namespace

TEST_CASE("tracker: the flow term follows a texture sliding along a plane, ICP alone does not",
          "[tracker][flow]") {
  auto params = method_preset("super");
  params.fuse = false;  // the slid texture would otherwise be fused onto the still surfels
  const auto without = follow(params, 3);
  params.flow.weight = kPresetFlowWeight;
  CHECK(without.back() > 6.0);                // 8 px of motion, unseen
  for (std::uint32_t subsample : {1u, 2u}) {  // full size (discs), half size (point_splat)
    params.flow.render_subsample = subsample;
    const auto with = follow(params, 3);
    INFO("render_subsample " << subsample << ": error without flow " << without.back()
                             << " px, with " << with.back() << " px");
    CHECK(with[0] < 0.5);
    CHECK(with.back() < 0.5);
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("tracker: a blank frame gives no flow, is reported, and tracking goes on",
          "[tracker][flow]") {
  for (const auto source : {FlowParams::Source::model, FlowParams::Source::frame}) {
    const bool model = source == FlowParams::Source::model;
    CAPTURE(model);
    auto params = method_preset("super");
    params.fuse = false;
    params.flow.weight = kPresetFlowWeight;
    params.flow.source = source;
    std::vector<FrameResult> results;
    follow(params, 3, 1, &results);
    REQUIRE(results.size() == 3);
    CHECK(results[1].flow_problem.find("blank") != std::string::npos);
    CHECK(results[1].status == FrameStatus::tracked);
    CHECK(results[1].flow_residuals == 0);
    if (model) {  // the rendered model is the reference, not the blank frame: flow again
      CHECK(results[2].flow_problem.empty());
      CHECK(results[2].flow_residuals > 100);
    } else {
      CHECK(results[2].flow_problem.find("blank") != std::string::npos);  // from the blank one
    }
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE(
    "tracker: flow from the previous frame (flow.source frame) follows the sliding texture too",
    "[tracker][flow]") {
  auto params = method_preset("super");
  params.fuse = false;
  params.flow.weight = kPresetFlowWeight;
  params.flow.source = FlowParams::Source::frame;
  const auto frame = follow(params, 3);
  CHECK(frame.back() < 0.5);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("tracker: a frame whose warm start loses every ICP pair solves again from identity",
          "[tracker][flow]") {
  // The plane steps 2 mm away, then back. The second frame's warm start repeats half of the
  // first step (1 mm on top of the 2 mm), which puts every surfel more than the 2.5 mm ICP
  // threshold from the plane: no pairs. From identity (2 mm) the frame tracks.
  auto& ctx = test::gpu();
  auto params = method_preset("super");
  params.fuse = false;
  params.flow.weight = kPresetFlowWeight;
  params.solver.warm_start = 0.5;
  params.solver.icp_max_distance_m = 0.0025;
  Tracker tr(ctx, kCam, params);
  std::vector<FrameResult> results;
  std::vector<float> mean_z;
  std::vector<std::int64_t> ids;
  for (const float z : {0.100f, 0.102f, 0.100f}) {
    auto f = sliding_plane(0.0f);
    std::fill(f.depth.begin(), f.depth.end(), z);
    results.push_back(tr.track({f.depth, f.rgb, {}, {}, {}, 0}));
    if (ids.empty()) {
      std::vector<glm::vec2> px;
      for (float y = 30; y <= 90; y += 15)
        for (float x = 30; x <= 130; x += 20) px.emplace_back(x, y);
      ids = tr.bind(px, 0.005f);
    }
    double sum = 0;
    std::size_t n = 0;
    for (const auto& p : tr.positions(ids))
      if (p) {
        sum += p->z;
        ++n;
      }
    REQUIRE(n == ids.size());
    mean_z.push_back(static_cast<float>(sum / static_cast<double>(n)));
  }
  INFO("model depth after each frame: " << mean_z[0] << ", " << mean_z[1] << ", " << mean_z[2]);
  REQUIRE(results[1].status == FrameStatus::tracked);
  // The first step was followed far enough that half of it again exceeds the threshold.
  REQUIRE(mean_z[1] + 0.5f * (mean_z[1] - mean_z[0]) - 0.100f > 0.0026f);
  CHECK(results[2].status == FrameStatus::tracked);
  CHECK(results[2].correspondences > 1000);
  CHECK(std::abs(mean_z[2] - 0.100f) < 0.0003f);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE(
    "tracker: params() shows the DIS level the image width gave (flow.finest_scale -1)"
    " and the Gauss-Newton steps the terms gave",
    "[tracker][flow]") {
  auto& ctx = test::gpu();
  for (auto [w, h, level] : {std::tuple{640u, 480u, 1}, std::tuple{1280u, 1024u, 2}}) {
    const CameraIntrinsics cam{500.0f, 500.0f, w / 2.0f - 0.5f, h / 2.0f - 0.5f, w, h};
    CHECK(Tracker(ctx, cam, method_preset("semantic-super")).params().flow.finest_scale == level);
  }
  auto params = method_preset("semantic-super");
  params.flow.finest_scale = 0;  // set: kept
  CHECK(Tracker(ctx, kCam, params).params().flow.finest_scale == 0);
  // Likewise the Gauss-Newton steps (solver.gn_iterations 0): four with the flow term, five
  // without, a number set kept.
  CHECK(Tracker(ctx, kCam, params).params().solver.gn_iterations == 4);
  params.flow.weight = 0;
  CHECK(Tracker(ctx, kCam, params).params().solver.gn_iterations == 5);
  params.solver.gn_iterations = 3;
  CHECK(Tracker(ctx, kCam, params).params().solver.gn_iterations == 3);
  REQUIRE_NO_VALIDATION_MESSAGES();
}
