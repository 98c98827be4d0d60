// CPU reference of the render loss and its gradient (render_loss.h), in double.
#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "semsuper/tracker/render_loss.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::tracker {

std::vector<double> ssim_window(int r, float sigma) {
  std::vector<double> g;
  double sum = 0;
  for (int y = -r; y <= r; ++y)
    for (int x = -r; x <= r; ++x) {
      g.push_back(std::exp(-(x * x + y * y) / (2.0 * sigma * sigma)));
      sum += g.back();
    }
  for (auto& v : g) v /= sum;
  return g;
}

namespace {

// out(p) = sum_q g(q - p) in(q), zero outside the image (g is symmetric).
std::vector<double> window_sum(const std::vector<double>& in, int w, int h, int r,
                               const std::vector<double>& g) {
  std::vector<double> out(in.size(), 0.0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double s = 0;
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
          s += g[static_cast<std::size_t>((dy + r) * (2 * r + 1) + dx + r)] *
               in[static_cast<std::size_t>(yy) * w + xx];
        }
      out[static_cast<std::size_t>(y) * w + x] = s;
    }
  return out;
}

constexpr int kBucketRadius = 2;  // 5 x 5 neighbourhood of buckets

}  // namespace

RenderLossResult render_loss_reference(const CameraIntrinsics& cam,
                                       std::span<const glm::vec4> positions,
                                       std::span<const float> grey, std::span<const float> image,
                                       const RenderLossSettings& st) {
  const int W = static_cast<int>(cam.width), H = static_cast<int>(cam.height);
  const std::size_t n = std::size_t{cam.width} * cam.height;
  if (image.size() != n || grey.size() != positions.size())
    throw std::invalid_argument(
        "render loss: the image must have one value per pixel and grey "
        "one per surfel");
  const auto bucket = fusion_index_map_reference(cam, positions);
  const double s2 = 2.0 * st.sigma_px * st.sigma_px;
  auto centre = [&](std::uint32_t i) {
    const glm::dvec3 x(positions[i]);
    return glm::dvec2(cam.fx * x.x / x.z + cam.cx, cam.fy * x.y / x.z + cam.cy);
  };
  // The contributors of pixel p: bucket surfels of its neighbourhood within the depth window.
  auto contributors = [&](int px, int py, std::vector<std::uint32_t>& out) {
    out.clear();
    double zmin = std::numeric_limits<double>::infinity();
    for (int dy = -kBucketRadius; dy <= kBucketRadius; ++dy)
      for (int dx = -kBucketRadius; dx <= kBucketRadius; ++dx) {
        const int x = px + dx, y = py + dy;
        if (x < 0 || y < 0 || x >= W || y >= H) continue;
        const std::uint32_t b = bucket[static_cast<std::size_t>(y) * W + x];
        if (b == kNoSurfel) continue;
        out.push_back(b);
        zmin = std::min(zmin, static_cast<double>(positions[b].z));
      }
    std::erase_if(out, [&](std::uint32_t b) { return positions[b].z > zmin + st.depth_window_m; });
  };

  RenderLossResult res;
  res.rendered.assign(n, 0.0f);
  res.weight.assign(n, 0.0f);
  res.ssim.assign(n, 0.0f);
  std::vector<double> y(n, 0.0), wsum(n, 0.0), mask(n, 0.0);
  std::vector<std::uint32_t> c;
  for (int py = 0; py < H; ++py)
    for (int px = 0; px < W; ++px) {
      contributors(px, py, c);
      double ws = 0, yv = 0;
      for (auto b : c) {
        const glm::dvec2 d = glm::dvec2(px, py) - centre(b);
        const double w = std::exp(-glm::dot(d, d) / s2);
        ws += w;
        yv += w * grey[b];
      }
      const std::size_t i = static_cast<std::size_t>(py) * W + px;
      if (ws > 0) {
        y[i] = yv / ws;
        wsum[i] = ws;
        mask[i] = 1.0;
      }
      res.rendered[i] = static_cast<float>(y[i]);
      res.weight[i] = static_cast<float>(ws);
    }

  // SSIM statistics.
  const int r = st.window_radius;
  const auto g = ssim_window(r, st.window_sigma);
  std::vector<double> x(image.begin(), image.end()), xx(n), yy(n), xy(n);
  for (std::size_t i = 0; i < n; ++i) {
    xx[i] = x[i] * x[i];
    yy[i] = y[i] * y[i];
    xy[i] = x[i] * y[i];
  }
  const auto mx = window_sum(x, W, H, r, g), my = window_sum(y, W, H, r, g),
             sxx = window_sum(xx, W, H, r, g), syy = window_sum(yy, W, H, r, g),
             sxy = window_sum(xy, W, H, r, g), cover = window_sum(mask, W, H, r, g);
  std::vector<bool> scored(n, false);
  std::vector<double> S(n, 0.0);
  double sum = 0;
  for (int py = r; py < H - r; ++py)
    for (int px = r; px < W - r; ++px) {
      const std::size_t i = static_cast<std::size_t>(py) * W + px;
      if (cover[i] < 1.0 - 1e-4) continue;
      const double vx = sxx[i] - mx[i] * mx[i], vy = syy[i] - my[i] * my[i],
                   cxy = sxy[i] - mx[i] * my[i];
      const double n1 = 2 * mx[i] * my[i] + st.c1, n2 = 2 * cxy + st.c2,
                   d1 = mx[i] * mx[i] + my[i] * my[i] + st.c1, d2 = vx + vy + st.c2;
      S[i] = n1 * n2 / (d1 * d2);
      scored[i] = true;
      ++res.scored;
      sum += 0.25 * (1 - S[i]) * (1 - S[i]);
      res.ssim[i] = static_cast<float>(S[i]);
    }
  res.loss = res.scored ? sum / static_cast<double>(res.scored) : 0.0;

  // Adjoint of SSIM: per scored pixel the loss's derivatives with respect to mu_y, sigma_y^2
  // and sigma_xy, then dL/dy(q) by window sums (the window is symmetric).
  std::vector<double> A(n, 0.0), B(n, 0.0), Cc(n, 0.0), Bmy(n, 0.0), Cmx(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!scored[i]) continue;
    const double dS = -0.5 * (1 - S[i]) / static_cast<double>(res.scored);  // dL/dS
    const double vx = sxx[i] - mx[i] * mx[i], vy = syy[i] - my[i] * my[i],
                 cxy = sxy[i] - mx[i] * my[i];
    const double n1 = 2 * mx[i] * my[i] + st.c1, n2 = 2 * cxy + st.c2,
                 d1 = mx[i] * mx[i] + my[i] * my[i] + st.c1, d2 = vx + vy + st.c2;
    A[i] = dS * (2 * mx[i] * n2 / (d1 * d2) - S[i] * 2 * my[i] / d1);  // d/d mu_y
    B[i] = dS * (-S[i] / d2);                                          // d/d sigma_y^2
    Cc[i] = dS * (2 * n1 / (d1 * d2));                                 // d/d sigma_xy
    Bmy[i] = B[i] * my[i];
    Cmx[i] = Cc[i] * mx[i];
  }
  const auto gA = window_sum(A, W, H, r, g), gB = window_sum(B, W, H, r, g),
             gC = window_sum(Cc, W, H, r, g), gBmy = window_sum(Bmy, W, H, r, g),
             gCmx = window_sum(Cmx, W, H, r, g);
  std::vector<double> dy(n);
  for (std::size_t q = 0; q < n; ++q)
    dy[q] = gA[q] + 2 * y[q] * gB[q] - 2 * gBmy[q] + x[q] * gC[q] - gCmx[q];

  // Through the blend to the projected centres, then to the camera-frame positions.
  res.grad_uv.assign(positions.size(), glm::dvec2(0));
  res.grad_x.assign(positions.size(), glm::dvec3(0));
  for (int py = 0; py < H; ++py)
    for (int px = 0; px < W; ++px) {
      const std::size_t i = static_cast<std::size_t>(py) * W + px;
      if (wsum[i] <= 0 || dy[i] == 0) continue;
      contributors(px, py, c);
      for (auto b : c) {
        const glm::dvec2 d = glm::dvec2(px, py) - centre(b);
        const double w = std::exp(-glm::dot(d, d) / s2);
        // dR/du_b = (w_b / W) (g_b - R) d / sigma^2
        res.grad_uv[b] += dy[i] * (w / wsum[i]) * (grey[b] - y[i]) * d * (2.0 / s2);
      }
    }
  for (std::size_t b = 0; b < positions.size(); ++b) {
    const glm::dvec3 p(positions[b]);
    if (!(p.z > 1e-4)) continue;
    const glm::dvec2 gu = res.grad_uv[b];
    res.grad_x[b] = glm::dvec3(gu.x * cam.fx / p.z, gu.y * cam.fy / p.z,
                               -(gu.x * cam.fx * p.x + gu.y * cam.fy * p.y) / (p.z * p.z));
  }
  return res;
}

void scale_rows(std::vector<float>& rows, float factor) {
  for (std::size_t base = 0; base + kIcpRowFloats <= rows.size(); base += kIcpRowFloats) {
    rows[base] *= factor;  // [1] valid, [2..3] unused, [4..7] node ids stay
    for (std::size_t c = 8; c < kIcpRowFloats; ++c) rows[base + c] *= factor;
  }
}

std::vector<float> render_rows_reference(const CameraIntrinsics& cam, const Rigid& global,
                                         std::span<const GpuNode> nodes,
                                         const SurfelArrays& surfels,
                                         std::span<const glm::vec4> gradients, std::uint32_t stride,
                                         float sqrt_alpha, float sqrt_kappa) {
  stride = std::max(stride, 1u);
  const auto n = static_cast<std::uint32_t>(surfels.size());
  const std::uint32_t rows_n = (n + stride - 1) / stride;
  std::vector<float> rows(std::size_t{rows_n} * kIcpRowFloats, 0.0f);
  for (std::uint32_t k = 0; k < rows_n; ++k) {
    const std::uint32_t s = k * stride;
    const glm::vec3 g(gradients[s]);
    const float len = glm::length(g);
    if (!(len > 0.0f)) continue;
    glm::vec3 pw, nw, y;
    warp_surfel(global, nodes, surfels.positions[s], surfels.normals[s], surfels.node_ids[s],
                surfels.weights[s], pw, nw, &y);
    if (!(pw.z > 1e-4f)) continue;
    const float sqrt_lambda = sqrt_alpha * sqrt_kappa * cam.fx / pw.z;
    const float r = sqrt_alpha * sqrt_alpha * len / (2.0f * sqrt_lambda);
    write_jacobian_row(&rows[std::size_t{k} * kIcpRowFloats], r, sqrt_lambda * g / len, global,
                       nodes, surfels.positions[s], y, surfels.node_ids[s], surfels.weights[s]);
  }
  return rows;
}

}  // namespace semsuper::tracker
