// The tool's likelihood: the model's primitives placed and projected (convex hulls of a few
// hundred contour samples each), scored against the observed tool silhouette and depth
// (PoseCost), and the silhouette rasterised for masks. The filter over it: particle_filter.cpp.
#include "semsuper/tool/particle_filter.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>


namespace semsuper::tool {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr std::size_t kMinContourSamples = 8;
constexpr int kRimPoints = 16;

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

struct Projector {
  const io::CameraInfo& c;
  Vec2 operator()(const Vec3& p) const {
    return {c.fx * p.x() / p.z() + c.cx, c.fy * p.y() / p.z() + c.cy};
  }
};

double cross2(const Vec2& a, const Vec2& b, const Vec2& q) {
  return (b.x() - a.x()) * (q.y() - a.y()) - (b.y() - a.y()) * (q.x() - a.x());
}

// Andrew's monotone chain; counter-clockwise in image coordinates (y down: clockwise on screen).
std::vector<Vec2> convex_hull(std::vector<Vec2> pts) {
  if (pts.size() < 3) return pts;
  std::sort(pts.begin(), pts.end(), [](const Vec2& a, const Vec2& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  std::vector<Vec2> h(2 * pts.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross2(h[k - 2], h[k - 1], pts[i]) <= 0) --k;
    h[k++] = pts[i];
  }
  for (std::size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross2(h[k - 2], h[k - 1], pts[i - 1]) <= 0) --k;
    h[k++] = pts[i - 1];
  }
  h.resize(k - 1);
  return h;
}

// Inside a convex counter-clockwise polygon by more than `margin` pixels.
bool inside_hull(const std::vector<Vec2>& h, const Vec2& q, double margin) {
  if (h.size() < 3) return false;
  for (std::size_t i = 0; i < h.size(); ++i) {
    const Vec2& a = h[i];
    const Vec2& b = h[(i + 1) % h.size()];
    if (cross2(a, b, q) <= margin * (b - a).norm()) return false;
  }
  return true;
}

// Two unit vectors perpendicular to `d` and to each other.
void perpendicular(const Vec3& d, Vec3& u, Vec3& w) {
  const Vec3 a = std::abs(d.z()) < 0.9 ? Vec3::UnitZ() : Vec3::UnitX();
  u = d.cross(a).normalized();
  w = d.cross(u);
}

// A primitive in the camera frame, clipped to the near plane; false when behind it.
struct Placed {
  Primitive::Kind kind;
  Vec3 a, b;  // axis (cylinder / capsule)
  double r = 0;
  std::array<Vec3, 8> corners;  // box
};

constexpr double kNearM = 1e-3;

bool place(const Primitive& p, const Eigen::Isometry3d& T, Placed& out) {
  out.kind = p.kind;
  if (p.kind == Primitive::Kind::box) {
    for (int k = 0; k < 8; ++k) {
      const Vec3 s((k & 1 ? 0.5 : -0.5) * p.box_size_m.x(), (k & 2 ? 0.5 : -0.5) * p.box_size_m.y(),
                   (k & 4 ? 0.5 : -0.5) * p.box_size_m.z());
      out.corners[static_cast<std::size_t>(k)] = T * (p.box_pose * s);
      if (out.corners[static_cast<std::size_t>(k)].z() < kNearM) return false;
    }
    return true;
  }
  out.r = p.radius_m;
  out.a = T * p.from;
  out.b = T * p.to;
  const double near = kNearM + 1.5 * p.radius_m;
  if (out.a.z() < near && out.b.z() < near) return false;
  if (out.a.z() < near) out.a += (out.b - out.a) * (near - out.a.z()) / (out.b.z() - out.a.z());
  if (out.b.z() < near) out.b += (out.a - out.b) * (near - out.b.z()) / (out.a.z() - out.b.z());
  return true;
}

std::vector<Vec2> projected_hull(const Placed& p, const Projector& proj) {
  std::vector<Vec2> pts;
  if (p.kind == Primitive::Kind::box) {
    for (const auto& c : p.corners) pts.push_back(proj(c));
    return convex_hull(std::move(pts));
  }
  const Vec3 d = (p.b - p.a).normalized();
  for (const Vec3* end : {&p.a, &p.b}) {
    Vec3 u, w;
    if (p.kind == Primitive::Kind::cylinder)
      perpendicular(d, u, w);  // the rim circles
    else
      perpendicular(end->normalized(), u, w);  // the spheres' outlines, facing the camera
    static const auto circle = [] {
      std::array<Vec2, kRimPoints> c;
      for (int k = 0; k < kRimPoints; ++k) {
        const double a = 2 * std::numbers::pi * k / kRimPoints;
        c[static_cast<std::size_t>(k)] = Vec2(std::cos(a), std::sin(a));
      }
      return c;
    }();
    for (const auto& cs : circle) {
      pts.push_back(proj(*end + p.r * (cs.x() * u + cs.y() * w)));
    }
  }
  return convex_hull(std::move(pts));
}

// Liang-Barsky clip of segment a-b to [lo, hi]; false when nothing is left.
bool clip_segment(Vec2& a, Vec2& b, const Vec2& lo, const Vec2& hi) {
  double t0 = 0, t1 = 1;
  const Vec2 d = b - a;
  const double p[4] = {-d.x(), d.x(), -d.y(), d.y()};
  const double q[4] = {a.x() - lo.x(), hi.x() - a.x(), a.y() - lo.y(), hi.y() - a.y()};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0) {
      if (q[i] < 0) return false;
      continue;
    }
    const double t = q[i] / p[i];
    if (p[i] < 0)
      t0 = std::max(t0, t);
    else
      t1 = std::min(t1, t);
    if (t0 > t1) return false;
  }
  const Vec2 a0 = a;
  a = a0 + t0 * d;
  b = a0 + t1 * d;
  return true;
}

float bilinear(const std::vector<float>& img, std::uint32_t W, std::uint32_t H, const Vec2& q) {
  const double x = std::clamp(q.x(), 0.0, static_cast<double>(W - 1));
  const double y = std::clamp(q.y(), 0.0, static_cast<double>(H - 1));
  const auto x0 = static_cast<std::uint32_t>(x), y0 = static_cast<std::uint32_t>(y);
  const std::uint32_t x1 = std::min(x0 + 1, W - 1), y1 = std::min(y0 + 1, H - 1);
  const auto tx = static_cast<float>(x - x0), ty = static_cast<float>(y - y0);
  const float a = img[std::size_t{y0} * W + x0], b = img[std::size_t{y0} * W + x1];
  const float c = img[std::size_t{y1} * W + x0], d = img[std::size_t{y1} * W + x1];
  return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

struct PlacedTool {
  std::vector<Placed> prims;
  std::vector<std::vector<Vec2>> hulls;
  // Per hull: inward unit normals and offsets of its edges (n.q >= d inside), bounding box.
  std::vector<std::vector<std::pair<Vec2, double>>> edges;
  std::vector<std::array<double, 4>> bounds;
};

// Inside hull `j` of `t` by more than `margin` pixels; the same test as inside_hull.
bool inside_placed(const PlacedTool& t, std::size_t j, const Vec2& q, double margin) {
  const auto& b = t.bounds[j];
  if (q.x() < b[0] || q.x() > b[1] || q.y() < b[2] || q.y() > b[3]) return false;
  if (t.edges[j].size() < 3) return false;
  for (const auto& [n, d] : t.edges[j])
    if (n.dot(q) - d <= margin) return false;
  return true;
}

PlacedTool place_tool(const ToolModel& model, const std::vector<Eigen::Isometry3d>& T,
                      const io::CameraInfo& camera) {
  PlacedTool t;
  const Projector proj{camera};
  for (std::size_t j = 0; j < model.joints.size(); ++j)
    for (const auto& g : model.joints[j].geometry) {
      Placed p;
      if (!place(g, T[j], p)) continue;
      t.hulls.push_back(projected_hull(p, proj));
      t.prims.push_back(p);
      const auto& h = t.hulls.back();
      std::vector<std::pair<Vec2, double>> e;
      std::array<double, 4> b = {1e300, -1e300, 1e300, -1e300};
      for (std::size_t i = 0; i < h.size(); ++i) {
        const Vec2& a = h[i];
        const Vec2 d = h[(i + 1) % h.size()] - a;
        const double len = d.norm();
        // cross2(a, a + d, q) > margin |d|  <=>  n.(q - a) > margin with n = (-d.y, d.x) / |d|.
        const Vec2 n = len > 0 ? Vec2(-d.y(), d.x()) / len : Vec2(0, 0);
        e.emplace_back(n, n.dot(a));
        b = {std::min(b[0], a.x()), std::max(b[1], a.x()), std::min(b[2], a.y()),
             std::max(b[3], a.y())};
      }
      t.edges.push_back(std::move(e));
      t.bounds.push_back(b);
    }
  return t;
}

}  // namespace

ToolObservation prepare_observation(std::uint32_t W, std::uint32_t H,
                                    const std::vector<std::uint8_t>& mask,
                                    const std::vector<float>& depth, double truncation_px) {
  const std::size_t n = std::size_t{W} * H;
  if (mask.size() != n) throw std::invalid_argument("tool mask size differs from the image");
  if (!depth.empty() && depth.size() != n)
    throw std::invalid_argument("depth size differs from the image");
  ToolObservation o;
  o.width = W;
  o.height = H;
  o.depth_m = depth;
  o.tool_mask.assign(n, 0);
  const auto tau = static_cast<float>(truncation_px);
  o.signed_distance_px.assign(n, tau);
  int x0 = static_cast<int>(W), y0 = static_cast<int>(H), x1 = -1, y1 = -1;
  for (std::uint32_t y = 0; y < H; ++y)
    for (std::uint32_t x = 0; x < W; ++x)
      if (mask[std::size_t{y} * W + x]) {
        o.tool_mask[std::size_t{y} * W + x] = 1;
        ++o.tool_pixels;
        x0 = std::min(x0, static_cast<int>(x));
        x1 = std::max(x1, static_cast<int>(x));
        y0 = std::min(y0, static_cast<int>(y));
        y1 = std::max(y1, static_cast<int>(y));
      }
  if (o.tool_pixels == 0) return o;
  // Only a band around the tool can be nearer than the truncation to its boundary.
  const int m = static_cast<int>(std::ceil(truncation_px)) + 2;
  x0 = std::max(0, x0 - m);
  y0 = std::max(0, y0 - m);
  x1 = std::min(static_cast<int>(W) - 1, x1 + m);
  y1 = std::min(static_cast<int>(H) - 1, y1 + m);
  const int rw = x1 - x0 + 1, rh = y1 - y0 + 1;
  cv::Mat outside(rh, rw, CV_8U), inside(rh, rw, CV_8U);
  for (int y = 0; y < rh; ++y)
    for (int x = 0; x < rw; ++x) {
      const bool t =
          o.tool_mask[static_cast<std::size_t>(y + y0) * W + static_cast<std::size_t>(x + x0)];
      outside.at<std::uint8_t>(y, x) = t ? 0 : 255;  // distance to the nearest tool pixel
      inside.at<std::uint8_t>(y, x) = t ? 255 : 0;   // distance to the nearest other pixel
    }
  cv::Mat d_out, d_in;
  cv::distanceTransform(outside, d_out, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::distanceTransform(inside, d_in, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  for (int y = 0; y < rh; ++y)
    for (int x = 0; x < rw; ++x) {
      const std::size_t i = static_cast<std::size_t>(y + y0) * W + static_cast<std::size_t>(x + x0);
      const float s =
          o.tool_mask[i] ? -(d_in.at<float>(y, x) - 0.5f) : d_out.at<float>(y, x) - 0.5f;
      o.signed_distance_px[i] = std::clamp(s, -tau, tau);
    }
  return o;
}

double PoseCost::log_likelihood(const ToolFilterParams& p) const {
  return -(silhouette_px / p.silhouette_sigma_px + (p.use_depth ? depth_mm / p.depth_sigma_mm : 0));
}

PoseCost pose_cost(const ToolModel& model, const std::vector<Eigen::Isometry3d>& T,
                   const io::CameraInfo& camera, const ToolObservation& obs,
                   const ToolFilterParams& params) {
  PoseCost c;
  const PlacedTool tool = place_tool(model, T, camera);
  const std::uint32_t W = obs.width, H = obs.height;
  const Vec2 lo(0, 0), hi(W - 1.0, H - 1.0);
  const double tau = params.truncation_px;
  double sum = 0;
  for (std::size_t i = 0; i < tool.hulls.size(); ++i) {
    const auto& h = tool.hulls[i];
    for (std::size_t e = 0; e < h.size(); ++e) {
      Vec2 a = h[e], b = h[(e + 1) % h.size()];
      if (!clip_segment(a, b, lo, hi)) continue;
      const double len = (b - a).norm();
      const int n = static_cast<int>(std::ceil(len / params.contour_step_px));
      for (int k = 0; k < n; ++k) {
        const Vec2 q = a + (b - a) * ((k + 0.5) / n);
        bool hidden = false;
        for (std::size_t j = 0; j < tool.hulls.size() && !hidden; ++j)
          hidden = j != i && inside_placed(tool, j, q, 1.0);
        if (hidden) continue;
        sum +=
            std::min(tau, static_cast<double>(std::abs(bilinear(obs.signed_distance_px, W, H, q))));
        ++c.contour_samples;
      }
    }
  }
  c.silhouette_px = c.contour_samples ? sum / static_cast<double>(c.contour_samples) : tau;
  if (params.use_depth && !obs.depth_m.empty()) {
    const Projector proj{camera};
    const double td = params.depth_truncation_mm;
    double dsum = 0;
    for (const auto& p : tool.prims) {
      if (p.kind == Primitive::Kind::box) continue;
      const Vec3 d = (p.b - p.a).normalized();
      const double len = (p.b - p.a).norm();
      const int k_max = std::clamp(static_cast<int>(std::lround(len / p.r)), 2, 24);
      for (int k = 0; k < k_max; ++k) {
        const Vec3 q = p.a + (p.b - p.a) * ((k + 0.5) / k_max);
        const double dist = q.norm();
        const Vec3 ray = q / dist;
        const double s = ray.cross(d).norm();
        if (s < 0.25) continue;  // seen along its axis: the front is ill-defined
        const double z_front = (dist - p.r / s) * ray.z();
        const Vec2 u = proj(q);
        const long x = std::lround(u.x()), y = std::lround(u.y());
        if (x < 0 || y < 0 || x >= static_cast<long>(W) || y >= static_cast<long>(H)) continue;
        const std::size_t i = static_cast<std::size_t>(y) * W + static_cast<std::size_t>(x);
        if (!obs.tool_mask[i] || !(obs.depth_m[i] > 0)) continue;
        dsum += std::min(td, 1000.0 * std::abs(obs.depth_m[i] - z_front));
        ++c.depth_samples;
      }
      (void)len;
    }
    c.depth_mm = c.depth_samples ? dsum / static_cast<double>(c.depth_samples) : 0.0;
  }
  return c;
}

std::vector<std::uint8_t> rasterise_silhouette(const ToolModel& model,
                                               const std::vector<Eigen::Isometry3d>& T,
                                               const io::CameraInfo& camera) {
  const std::uint32_t W = camera.width, H = camera.height;
  std::vector<std::uint8_t> out(std::size_t{W} * H, 0);
  const PlacedTool tool = place_tool(model, T, camera);
  for (const auto& h : tool.hulls) {
    if (h.size() < 3) continue;
    double xmin = 1e18, xmax = -1e18, ymin = 1e18, ymax = -1e18;
    for (const auto& p : h) {
      xmin = std::min(xmin, p.x());
      xmax = std::max(xmax, p.x());
      ymin = std::min(ymin, p.y());
      ymax = std::max(ymax, p.y());
    }
    const int x0 = std::max(0, static_cast<int>(std::ceil(xmin)));
    const int x1 = std::min(static_cast<int>(W) - 1, static_cast<int>(std::floor(xmax)));
    const int y0 = std::max(0, static_cast<int>(std::ceil(ymin)));
    const int y1 = std::min(static_cast<int>(H) - 1, static_cast<int>(std::floor(ymax)));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x)
        if (inside_hull(h, Vec2(x, y), 0.0)) out[static_cast<std::size_t>(y) * W + x] = 1;
  }
  return out;
}

}  // namespace semsuper::tool
