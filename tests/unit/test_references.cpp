// The CPU references are the spec of the kernels: check them against closed-form answers.
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include <cmath>
#include <limits>

#include "semsuper/tracker/ed_graph.h"
#include "semsuper/tracker/nearest_boundary.h"
#include "semsuper/tracker/partial_sums.h"
#include "semsuper/tracker/preprocess.h"
#include "semsuper/tracker/semantics.h"
#include "test_data.h"

using namespace semsuper;

TEST_CASE("depth_to_points_reference back-projects with the pinhole model", "[reference]") {
  tracker::CameraIntrinsics cam{100.0f, 200.0f, 2.0f, 1.0f, 5, 3};
  std::vector<float> depth(15, 0.5f);
  depth[0] = std::numeric_limits<float>::quiet_NaN();
  depth[1] = 0.0f;
  depth[2] = -1.0f;
  depth[3] = 20.0f;  // beyond the range
  depth[4] = std::numeric_limits<float>::infinity();
  const auto p = tracker::depth_to_points_reference(cam, depth, {0.01f, 10.0f});
  for (int i = 0; i < 5; ++i) CHECK(p[i] == glm::vec4(0.0f));
  // Pixel (u=4, v=2): x = (4 - 2) * 0.5 / 100, y = (2 - 1) * 0.5 / 200.
  const glm::vec4 q = p[2 * 5 + 4];
  CHECK(q.x == Approx(0.01f));
  CHECK(q.y == Approx(0.0025f));
  CHECK(q.z == 0.5f);
  CHECK(q.w == 1.0f);
  // Principal point: x = y = 0.
  CHECK(p[1 * 5 + 2].x == 0.0f);
  CHECK(p[1 * 5 + 2].y == 0.0f);
}

TEST_CASE("estimate_normals_reference recovers plane and sphere normals", "[reference]") {
  const auto cam = test::test_camera(64, 48);
  // Plane n . X = d with n = normalise(0.2, -0.1, -1) facing the camera, at about 0.1 m.
  const glm::vec3 n = glm::normalize(glm::vec3(0.2f, -0.1f, -1.0f));
  std::vector<float> depth(64 * 48);
  for (std::uint32_t v = 0; v < 48; ++v)
    for (std::uint32_t u = 0; u < 64; ++u) {
      const glm::vec3 ray((static_cast<float>(u) - cam.cx) / cam.fx,
                          (static_cast<float>(v) - cam.cy) / cam.fy, 1.0f);
      depth[v * 64 + u] = -0.1f / glm::dot(n, ray);  // n . (z ray) = -0.1
    }
  const auto points = tracker::depth_to_points_reference(cam, depth, {});
  auto normals = tracker::estimate_normals_reference(points, 64, 48);
  std::size_t valid = 0;
  for (std::uint32_t v = 0; v < 48; ++v)
    for (std::uint32_t u = 0; u < 64; ++u) {
      const auto& m = normals[v * 64 + u];
      const bool border = u == 0 || v == 0 || u == 63 || v == 47;
      CHECK((m.w > 0.5f) == !border);
      if (m.w > 0.5f) {
        ++valid;
        REQUIRE(glm::length(glm::vec3(m) - n) < 1e-4f);
      }
    }
  CHECK(valid == 62 * 46);

  // A hole invalidates the hole and its 8 neighbours.
  depth[20 * 64 + 30] = 0.0f;
  normals = tracker::estimate_normals_reference(tracker::depth_to_points_reference(cam, depth, {}),
                                                64, 48);
  for (int dv = -1; dv <= 1; ++dv)
    for (int du = -1; du <= 1; ++du) CHECK(normals[(20 + dv) * 64 + 30 + du].w == 0.0f);
  CHECK(normals[20 * 64 + 32].w == 1.0f);

  // Sphere of radius 5 cm centred 15 cm in front: normals point from the centre to the surface.
  const glm::vec3 c(0.0f, 0.0f, 0.15f);
  for (std::uint32_t v = 0; v < 48; ++v)
    for (std::uint32_t u = 0; u < 64; ++u) {
      const glm::vec3 ray = glm::normalize(glm::vec3((static_cast<float>(u) - cam.cx) / cam.fx,
                                                     (static_cast<float>(v) - cam.cy) / cam.fy, 1));
      const float b = glm::dot(ray, c), disc = b * b - glm::dot(c, c) + 0.05f * 0.05f;
      depth[v * 64 + u] = disc > 0 ? (b - std::sqrt(disc)) * ray.z : 0.0f;
    }
  const auto sp = tracker::depth_to_points_reference(cam, depth, {});
  normals = tracker::estimate_normals_reference(sp, 64, 48);
  std::size_t checked = 0;
  for (std::size_t i = 0; i < sp.size(); ++i)
    if (normals[i].w > 0.5f) {
      ++checked;
      const glm::vec3 expected = glm::normalize(glm::vec3(sp[i]) - c);
      REQUIRE(glm::dot(glm::vec3(normals[i]), expected) > 0.999f);
    }
  CHECK(checked > 1000);
}

TEST_CASE("partial_sums_reference groups rows and sum_rows adds in double", "[reference]") {
  std::vector<float> rows;
  for (int r = 0; r < 10; ++r) rows.insert(rows.end(), {1.0f, static_cast<float>(r)});
  const auto partials = tracker::partial_sums_reference(rows, 2, 4);
  REQUIRE(partials.size() == 3 * 2);
  CHECK(partials == std::vector<double>{4, 0 + 1 + 2 + 3, 4, 4 + 5 + 6 + 7, 2, 8 + 9});
  CHECK(tracker::sum_rows(rows, 2) == std::vector<double>{10, 45});
  CHECK_THROWS_AS(tracker::sum_rows(rows, 3), std::invalid_argument);
}

TEST_CASE("camera and depth-range validation name the problem", "[reference]") {
  tracker::CameraIntrinsics cam{500, 500, 320, 240, 640, 480};
  CHECK(cam.validate().empty());
  cam.fy = -1;
  CHECK_THAT(cam.validate(), Catch::Contains("focal"));
  cam = {500, 500, std::nanf(""), 240, 640, 480};
  CHECK_THAT(cam.validate(), Catch::Contains("principal"));
  cam = {500, 500, 320, 240, 0, 480};
  CHECK_THAT(cam.validate(), Catch::Contains("width"));
  CHECK(tracker::DepthRange{0.1f, 0.05f}.validate() != "");
}

TEST_CASE("JSD: zero for equal scores, ln 2 for disjoint ones, symmetric",
          "[reference][semantic]") {
  using semsuper::tracker::ClassScores;
  const std::vector<double> a{0.7, 0.2, 0.1, 0.0, 0.0}, b{0.1, 0.1, 0.3, 0.25, 0.25};
  CHECK(semsuper::tracker::jsd(a, a) == Approx(0.0).margin(1e-15));
  CHECK(semsuper::tracker::jsd(std::vector<double>{1, 0}, std::vector<double>{0, 1}) ==
        Approx(std::log(2.0)));
  CHECK(semsuper::tracker::jsd(a, b) == Approx(semsuper::tracker::jsd(b, a)));
  // Definition by hand: 0.5 KL(a || m) + 0.5 KL(b || m), m = (a + b) / 2.
  double expected = 0;
  for (std::size_t c = 0; c < a.size(); ++c) {
    const double m = 0.5 * (a[c] + b[c]);
    if (a[c] > 0) expected += 0.5 * a[c] * std::log(a[c] / m);
    if (b[c] > 0) expected += 0.5 * b[c] * std::log(b[c] / m);
  }
  CHECK(semsuper::tracker::jsd(a, b) == Approx(expected));
  // The float / vec4-group version the kernels mirror agrees (5 classes: two groups).
  ClassScores fa{}, fb{};
  for (std::size_t c = 0; c < a.size(); ++c) {
    fa[c / 4][static_cast<int>(c % 4)] = static_cast<float>(a[c]);
    fb[c / 4][static_cast<int>(c % 4)] = static_cast<float>(b[c]);
  }
  CHECK(semsuper::tracker::jsd(fa, fb, 2) == Approx(expected).epsilon(1e-5));
  CHECK(semsuper::tracker::argmax_class(fb, 2) == 2);
  // rho = exp(-JSD) stays in [1/2, 1] (REFERENCE section 4).
  CHECK(std::exp(-semsuper::tracker::jsd(fa, fb, 2)) >= 0.5);
}

TEST_CASE("jump flood step sequence is 1+JFA", "[reference][semantic]") {
  CHECK(semsuper::tracker::jump_flood_steps(640, 480) ==
        std::vector<int>{1, 512, 256, 128, 64, 32, 16, 8, 4, 2, 1});
  CHECK(semsuper::tracker::jump_flood_steps(16, 9) == std::vector<int>{1, 8, 4, 2, 1});
  // Limited reach (the morph term's 5 px + 1): N = 8.
  CHECK(semsuper::tracker::jump_flood_steps(640, 480, 6) == std::vector<int>{1, 4, 2, 1});
}

TEST_CASE("node index: nodes flung far apart or not finite neither fail nor change the skinning",
          "[reference]") {
  // Skinning: the 4 nearest nodes within reach_factor x their radius, weights exp(-d / r).
  tracker::EdGraph g;
  for (int i = 0; i < 6; ++i) {
    g.positions.emplace_back(0.005f * static_cast<float>(i % 3), 0.005f * static_cast<float>(i / 3),
                             0.1f);
    g.radius.push_back(0.005f);
  }
  const glm::vec3 p(0.004f, 0.002f, 0.1f);
  const auto near = tracker::NodeIndex(g, 3.0).skin(p);
  REQUIRE(near.valid);
  float sum = 0;
  for (float w : near.weights) sum += w;
  CHECK(sum == Approx(1.0f));
  CHECK(near.nodes[0] == 1);  // (0.005, 0, 0.1): 1.4 mm away, the nearest
  // A diverged solve: nodes thousands of kilometres away (a dense grid of 15 mm cells over that
  // extent would need ~1e24 cells: std::bad_alloc), and one not finite. The skinning near the
  // others is the same.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (const glm::vec3 far :
       {glm::vec3(1e4f, -1e4f, 1e4f), glm::vec3(-3e7f, 2e7f, 0.1f), glm::vec3(nan, 0.0f, 0.1f)}) {
    g.positions.push_back(far);
    g.radius.push_back(0.005f);
  }
  const tracker::NodeIndex index(g, 3.0);
  const auto again = index.skin(p);
  REQUIRE(again.valid);
  CHECK(again.nodes == near.nodes);
  CHECK(again.weights == near.weights);
  CHECK(!index.skin(glm::vec3(5.0f, 5.0f, 5.0f)).valid);  // nothing within reach there
  CHECK(index.skin(glm::vec3(1e4f, -1e4f, 1e4f)).nodes[0] == 6);
  // Past the key's range the neighbouring cells share a key: the lone node there is found
  // once, with all the weight (not four times at a quarter).
  const auto lone = index.skin(glm::vec3(-3e7f, 2e7f, 0.1f));
  REQUIRE(lone.valid);
  CHECK(lone.nodes[0] == 7);
  CHECK(lone.weights[0] == Approx(1.0f));
}
