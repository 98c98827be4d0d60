// The tool's particle filter: silhouette and depth likelihood, annealed weighting, systematic
// resampling. Host code; the costs are evaluated per particle on the projected primitives (a few
// hundred contour samples each), not on rendered images, so 300 particles fit a frame budget.
#include "semsuper/tool/particle_filter.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <numbers>
#include <stdexcept>

namespace semsuper::tool {

namespace {

double thread_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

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

std::string ToolFilterParams::validate() const {
  if (particles < 1 || particles > 1000000) return "particles must be in 1..1000000";
  if (!(init_rotation_deg >= 0 && init_translation_mm >= 0)) return "initial spread must be >= 0";
  if (!(walk_rotation_deg >= 0 && walk_translation_mm >= 0)) return "random walk must be >= 0";
  if (init_layers < 1 || layers < 1 || init_layers > 100 || layers > 100)
    return "layers must be in 1..100";
  if (!(silhouette_sigma_px > 0 && depth_sigma_mm > 0)) return "sigmas must be positive";
  if (!(truncation_px > 0 && depth_truncation_mm > 0)) return "truncations must be positive";
  if (!(contour_step_px >= 0.25)) return "contour step must be at least 0.25 px";
  if (min_tool_pixels < 1) return "min tool pixels must be at least 1";
  if (!(relock_px > 0)) return "relock threshold must be positive";
  if (!(prior_rotation_deg > 0 && prior_translation_mm > 0)) return "prior must be positive";
  if (!(bias_init_deg >= 0 && bias_walk_deg >= 0 && bias_prior_deg > 0))
    return "bias spreads must be >= 0 and the bias prior positive";
  return {};
}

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

Eigen::Isometry3d apply_correction(const Correction& x, const Eigen::Vector3d& pivot,
                                   const Eigen::Isometry3d& T_camera_x) {
  const Vec3 w = x.head<3>();
  const double angle = w.norm();
  const Eigen::Matrix3d R = angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                                      : Eigen::Matrix3d::Identity();
  Eigen::Isometry3d C = Eigen::Isometry3d::Identity();
  C.linear() = R;
  C.translation() = pivot - R * pivot + x.tail<3>();
  return C * T_camera_x;
}

ToolParticleFilter::ToolParticleFilter(ToolModel model, io::CameraInfo camera,
                                       ToolFilterParams params)
    : model_(std::move(model)), camera_(camera), params_(params), rng_(params.seed) {
  if (const auto why = params_.validate(); !why.empty()) throw std::invalid_argument(why);
  const auto actuated = model_.actuated();
  for (const auto& name : params_.bias_joints) {
    const int j = model_.find(name);
    const auto at = std::find(actuated.begin(), actuated.end(), j);
    if (j < 0 || at == actuated.end() ||
        model_.joints[static_cast<std::size_t>(j)].type != JointType::revolute)
      throw std::invalid_argument("bias joint '" + name + "' is not a revolute joint with " +
                                  "readings of tool " + model_.name);
    const auto k = static_cast<std::size_t>(at - actuated.begin());
    if (std::find(bias_index_.begin(), bias_index_.end(), k) != bias_index_.end())
      throw std::invalid_argument("bias joint '" + name + "' is named twice");
    bias_index_.push_back(k);
  }
  last_locked_bias_ = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(bias_index_.size()));
}

std::vector<Eigen::Isometry3d> ToolParticleFilter::biased_raw(
    const std::vector<double>& readings, const Eigen::Isometry3d& T_camera_base,
    const Eigen::VectorXd& bias) const {
  std::vector<double> q = readings;
  for (std::size_t b = 0; b < bias_index_.size() && bias_index_[b] < q.size(); ++b)
    q[bias_index_[b]] += bias(static_cast<Eigen::Index>(b));
  std::vector<Eigen::Isometry3d> T;
  for (const auto& t : forward_kinematics(model_, q)) T.push_back(T_camera_base * t);
  return T;
}

void ToolParticleFilter::diffuse(double rot, double trans, double bias) {
  std::normal_distribution<double> g(0.0, 1.0);
  for (std::size_t p = 0; p < particles_.size(); ++p) {
    auto& x = particles_[p];
    for (int k = 0; k < 3; ++k) x(k) += rot * g(rng_);
    for (int k = 3; k < 6; ++k) x(k) += trans * g(rng_);
    if (!biases_.empty())  // no draws without biases: the filter without them is unchanged
      for (Eigen::Index k = 0; k < biases_[p].size(); ++k) biases_[p](k) += bias * g(rng_);
  }
}

void ToolParticleFilter::resample(const std::vector<double>& w) {
  // Systematic: one uniform offset, N evenly spaced pointers into the cumulative weights.
  const std::size_t n = particles_.size();
  std::uniform_real_distribution<double> u(0.0, 1.0 / static_cast<double>(n));
  const double u0 = u(rng_);
  std::vector<Correction> next(n);
  std::vector<Eigen::VectorXd> next_bias(biases_.empty() ? 0 : n);
  double cum = w[0];
  std::size_t i = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double target = u0 + static_cast<double>(k) / static_cast<double>(n);
    while (target > cum && i + 1 < n) cum += w[++i];
    next[k] = particles_[i];
    if (!biases_.empty()) next_bias[k] = biases_[i];
  }
  particles_ = std::move(next);
  biases_ = std::move(next_bias);
}

ToolParticleFilter::Weighing ToolParticleFilter::weigh(const std::vector<Eigen::Isometry3d>& raw,
                                                       const std::vector<double>& readings,
                                                       const Eigen::Isometry3d& T_camera_base,
                                                       const ToolObservation& obs) {
  const std::size_t n = particles_.size();
  std::vector<double> logw(n);
  Weighing r;
  r.weights.resize(n);
  std::vector<Eigen::Isometry3d> T(raw.size());
  const double pr = params_.prior_rotation_deg * kDeg, pt = params_.prior_translation_mm / 1000;
  const double pb = params_.bias_prior_deg * kDeg;
  double best = -1e300;
  for (std::size_t k = 0; k < n; ++k) {
    const Correction& x = particles_[k];
    const auto own = biases_.empty() ? std::vector<Eigen::Isometry3d>{}
                                     : biased_raw(readings, T_camera_base, biases_[k]);
    const auto& from = biases_.empty() ? raw : own;
    for (std::size_t j = 0; j < from.size(); ++j) T[j] = apply_correction(x, pivot_, from[j]);
    const PoseCost c = pose_cost(model_, T, camera_, obs, params_);
    // The lumped error is bounded: a Gaussian prior keeps particles from wandering off to
    // misclassified blobs while the tool is out of view.
    logw[k] = c.log_likelihood(params_) -
              0.5 * (x.head<3>().squaredNorm() / (pr * pr) + x.tail<3>().squaredNorm() / (pt * pt));
    if (!biases_.empty()) logw[k] -= 0.5 * biases_[k].squaredNorm() / (pb * pb);
    r.max_samples = std::max(r.max_samples, c.contour_samples);
    if (logw[k] > best) {
      best = logw[k];
      r.best_silhouette_px = c.silhouette_px;
    }
  }
  double sum = 0;
  for (std::size_t k = 0; k < n; ++k) sum += (r.weights[k] = std::exp(logw[k] - best));
  for (auto& v : r.weights) v /= sum;
  return r;
}

ToolFilterUpdate ToolParticleFilter::update(const std::vector<double>& readings,
                                            const Eigen::Isometry3d& T_camera_base,
                                            const std::vector<std::uint8_t>& tool_mask,
                                            const std::vector<float>& depth_m) {
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = thread_cpu_ms();
  const ToolObservation obs =
      prepare_observation(camera_.width, camera_.height, tool_mask, depth_m, params_.truncation_px);
  auto u = update(readings, T_camera_base, &obs);
  u.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  u.cpu_ms = thread_cpu_ms() - c0;
  return u;
}

ToolFilterUpdate ToolParticleFilter::update(const std::vector<double>& readings,
                                            const Eigen::Isometry3d& T_camera_base,
                                            const ToolObservation* obs) {
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = thread_cpu_ms();
  ToolFilterUpdate u;
  u.raw =
      tool_pose(model_, readings, T_camera_base, camera_.fx, camera_.fy, camera_.cx, camera_.cy);
  const auto& raw = u.raw.T_camera_joint;
  const std::size_t n = static_cast<std::size_t>(params_.particles);
  const double rot0 = params_.init_rotation_deg * kDeg, trans0 = params_.init_translation_mm / 1000;
  const double rotw = params_.walk_rotation_deg * kDeg, transw = params_.walk_translation_mm / 1000;
  const double bias0 = params_.bias_init_deg * kDeg, biasw = params_.bias_walk_deg * kDeg;
  const auto nb = static_cast<Eigen::Index>(bias_index_.size());
  if (!started_) {
    pivot_ = u.raw.tip_camera_m;
    particles_.assign(n, Correction::Zero());
    if (nb > 0) biases_.assign(n, Eigen::VectorXd::Zero(nb));
    diffuse(rot0, trans0, bias0);
    started_ = true;
  } else {
    diffuse(rotw, transw, biasw);
  }
  std::vector<double> w(n, 1.0 / static_cast<double>(n));
  u.observed = obs && obs->tool_pixels >= params_.min_tool_pixels;
  if (u.observed) {
    if (obs->width != camera_.width || obs->height != camera_.height)
      throw std::invalid_argument("tool observation size differs from the camera");
    // The prediction (the kinematics with the particles' mean correction) puts the tool out of
    // the image: tool pixels there are misclassified, not the tool; keep the prediction.
    Correction predicted = Correction::Zero();
    for (const auto& x : particles_) predicted += x / static_cast<double>(n);
    Eigen::VectorXd predicted_bias = Eigen::VectorXd::Zero(nb);
    for (const auto& b : biases_) predicted_bias += b / static_cast<double>(n);
    std::vector<Eigen::Isometry3d> T_pred;
    for (const auto& T : nb > 0 ? biased_raw(readings, T_camera_base, predicted_bias) : raw)
      T_pred.push_back(apply_correction(predicted, pivot_, T));
    if (pose_cost(model_, T_pred, camera_, *obs, params_).contour_samples < kMinContourSamples)
      u.observed = false;
    Weighing first;
    if (u.observed) first = weigh(raw, readings, T_camera_base, *obs);
    // Annealing: weigh, resample, diffuse with a shrinking spread; the last layer's weights
    // give the estimate. Lost (or never found): the initial spread and more layers.
    auto run_layers = [&](int layers, double rot, double trans, double bias, Weighing* given) {
      double best_sil = 0;
      for (int l = 0; l < layers; ++l) {
        const Weighing r = l == 0 && given ? *given : weigh(raw, readings, T_camera_base, *obs);
        w = r.weights;
        best_sil = r.best_silhouette_px;
        if (l + 1 == layers) break;
        resample(w);
        const double f = std::pow(0.6, l + 1);
        diffuse(std::max(rotw * 0.5, rot * f), std::max(transw * 0.5, trans * f),
                std::max(biasw * 0.5, bias * f));
      }
      return best_sil;
    };
    if (u.observed) {
      double best_sil = locked_ ? run_layers(params_.layers, rotw, transw, biasw, &first)
                                : run_layers(params_.init_layers, rot0, trans0, bias0, &first);
      if (locked_ && best_sil > params_.relock_px) {
        // Lost: start again from the last estimate that fitted, with the initial spread.
        u.relocked = true;
        particles_.assign(n, last_locked_);
        if (nb > 0) biases_.assign(n, last_locked_bias_);
        diffuse(rot0, trans0, bias0);
        best_sil = run_layers(params_.init_layers, rot0, trans0, bias0, nullptr);
      }
      locked_ = best_sil <= params_.relock_px;
    } else {
      w.assign(n, 1.0 / static_cast<double>(n));
    }
  }
  // Estimate: the weighted mean (rotation vectors average well at these spreads).
  Correction mean = Correction::Zero();
  for (std::size_t k = 0; k < n; ++k) mean += w[k] * particles_[k];
  Eigen::VectorXd mean_bias = Eigen::VectorXd::Zero(nb);
  for (std::size_t k = 0; k < biases_.size(); ++k) mean_bias += w[k] * biases_[k];
  // The raw tip with a particle's biases (the readings' tip without biases).
  const auto biased_tip = [&](const Eigen::VectorXd& b) -> Eigen::Vector3d {
    if (nb == 0) return u.raw.tip_camera_m;
    std::vector<double> q = readings;
    for (std::size_t j = 0; j < bias_index_.size(); ++j)
      q[bias_index_[j]] += b(static_cast<Eigen::Index>(j));
    return T_camera_base * tip_position(model_, forward_kinematics(model_, q));
  };
  Eigen::Vector3d tip_mean = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> tips(n);
  for (std::size_t k = 0; k < n; ++k) {
    tips[k] = apply_correction(particles_[k], pivot_, Eigen::Isometry3d::Identity()) *
              biased_tip(nb > 0 ? biases_[k] : mean_bias);
    tip_mean += w[k] * tips[k];
  }
  double var = 0;
  for (std::size_t k = 0; k < n; ++k) var += w[k] * (tips[k] - tip_mean).squaredNorm();
  u.spread_mm = 1000 * std::sqrt(var);
  if (u.observed) resample(w);
  u.correction = mean;
  u.joint_bias_rad.assign(mean_bias.data(), mean_bias.data() + mean_bias.size());
  if (u.observed && locked_) {
    last_locked_ = mean;
    last_locked_bias_ = mean_bias;
  }
  for (const auto& T : nb > 0 ? biased_raw(readings, T_camera_base, mean_bias) : raw)
    u.filtered.T_camera_joint.push_back(apply_correction(mean, pivot_, T));
  u.filtered.tip_camera_m =
      apply_correction(mean, pivot_, Eigen::Isometry3d::Identity()) * biased_tip(mean_bias);
  const auto& q = u.filtered.tip_camera_m;
  u.filtered.tip_px = {camera_.fx * q.x() / q.z() + camera_.cx,
                       camera_.fy * q.y() / q.z() + camera_.cy};
  if (u.observed) u.cost = pose_cost(model_, u.filtered.T_camera_joint, camera_, *obs, params_);
  u.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  u.cpu_ms = thread_cpu_ms() - c0;
  return u;
}

}  // namespace semsuper::tool
