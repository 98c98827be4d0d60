#include "semsuper/tool/tool_surface.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "semsuper/tool/particle_filter.h"

namespace semsuper::tool {

namespace {

using Vec3 = Eigen::Vector3d;
constexpr double kPi = std::numbers::pi;

void perpendicular(const Vec3& d, Vec3& u, Vec3& w) {
  const Vec3 a = std::abs(d.z()) < 0.9 ? Vec3::UnitZ() : Vec3::UnitX();
  u = d.cross(a).normalized();
  w = d.cross(u);
}

double area(const Primitive& p) {
  if (p.kind == Primitive::Kind::box) {
    const auto& s = p.box_size_m;
    return 2 * (s.x() * s.y() + s.y() * s.z() + s.x() * s.z());
  }
  const double len = (p.to - p.from).norm(), r = p.radius_m;
  return 2 * kPi * r * len + (p.kind == Primitive::Kind::capsule ? 4 : 2) * kPi * r * r;
}

int steps(double length, double spacing) {
  return std::max(1, static_cast<int>(std::ceil(length / spacing)));
}

// Samples of one primitive in its joint's frame.
void sample(const Primitive& p, double s, std::vector<SurfaceSample>& out) {
  const double disc = 0.8 * s;
  const auto add = [&](const Vec3& x, const Vec3& n) { out.push_back({x, n, disc}); };
  if (p.kind == Primitive::Kind::box) {
    const Eigen::Matrix3d R = p.box_pose.linear();
    const Vec3 c = p.box_pose.translation();
    for (int axis = 0; axis < 3; ++axis)
      for (const double side : {-1.0, 1.0}) {
        const int a = (axis + 1) % 3, b = (axis + 2) % 3;
        const double la = p.box_size_m(a), lb = p.box_size_m(b);
        const int na = steps(la, s), nb = steps(lb, s);
        for (int i = 0; i < na; ++i)
          for (int j = 0; j < nb; ++j) {
            Vec3 q = Vec3::Zero();
            q(axis) = side * 0.5 * p.box_size_m(axis);
            q(a) = la * ((i + 0.5) / na - 0.5);
            q(b) = lb * ((j + 0.5) / nb - 0.5);
            Vec3 n = Vec3::Zero();
            n(axis) = side;
            add(c + R * q, R * n);
          }
      }
    return;
  }
  const Vec3 axis = p.to - p.from;
  const double len = axis.norm(), r = p.radius_m;
  if (!(r > 0)) return;
  const Vec3 d = len > 0 ? Vec3(axis / len) : Vec3::UnitZ();
  Vec3 u, w;
  perpendicular(d, u, w);
  const int around = std::max(8, steps(2 * kPi * r, s));
  if (len > 0) {  // the side
    const int along = steps(len, s);
    for (int i = 0; i < along; ++i) {
      const Vec3 c = p.from + axis * ((i + 0.5) / along);
      for (int k = 0; k < around; ++k) {
        const double a = 2 * kPi * (k + 0.5 * (i & 1)) / around;
        const Vec3 n = std::cos(a) * u + std::sin(a) * w;
        add(c + r * n, n);
      }
    }
  }
  for (const double end : {0.0, 1.0}) {
    const Vec3 c = end == 0 ? p.from : p.to;
    const Vec3 out_dir = end == 0 ? Vec3(-d) : d;
    if (p.kind == Primitive::Kind::cylinder) {  // a flat cap: rings out to the rim
      add(c, out_dir);
      const int rings = steps(r, s);
      for (int i = 1; i <= rings; ++i) {
        const double rho = r * i / rings;
        const int n = std::max(6, steps(2 * kPi * rho, s));
        for (int k = 0; k < n; ++k) {
          const double a = 2 * kPi * k / n;
          add(c + rho * (std::cos(a) * u + std::sin(a) * w), out_dir);
        }
      }
    } else {  // a hemisphere: rings of latitude from the equator to the pole
      const int rings = std::max(2, steps(0.5 * kPi * r, s));
      for (int i = 0; i < rings; ++i) {
        const double lat = 0.5 * kPi * (i + 0.5) / rings;
        const int n = std::max(6, steps(2 * kPi * r * std::cos(lat), s));
        for (int k = 0; k < n; ++k) {
          const double a = 2 * kPi * k / n;
          const Vec3 nrm =
              std::cos(lat) * (std::cos(a) * u + std::sin(a) * w) + std::sin(lat) * out_dir;
          add(c + r * nrm, nrm);
        }
      }
      add(c + r * out_dir, out_dir);
    }
  }
}

}  // namespace

std::vector<SurfaceSample> sample_tool_surface(const ToolModel& model,
                                               const std::vector<Eigen::Isometry3d>& T,
                                               const SurfaceSampling& sampling) {
  double total = 0;
  for (const auto& j : model.joints)
    for (const auto& g : j.geometry) total += area(g);
  double s = std::max(sampling.spacing_m, 1e-6);
  if (sampling.max_samples > 0 && total / (s * s) > static_cast<double>(sampling.max_samples))
    s = std::sqrt(total / static_cast<double>(sampling.max_samples));
  std::vector<SurfaceSample> out;
  for (std::size_t j = 0; j < model.joints.size() && j < T.size(); ++j) {
    const std::size_t first = out.size();
    for (const auto& g : model.joints[j].geometry) sample(g, s, out);
    for (std::size_t k = first; k < out.size(); ++k) {
      out[k].position_m = T[j] * out[k].position_m;
      out[k].normal = T[j].linear() * out[k].normal;
    }
  }
  return out;
}

std::vector<std::uint8_t> tool_exclusion_mask(const ToolModel& model,
                                              const std::vector<Eigen::Isometry3d>& T,
                                              const io::CameraInfo& camera, double dilate_px) {
  auto mask = rasterise_silhouette(model, T, camera);
  const int r = static_cast<int>(std::lround(std::max(0.0, dilate_px)));
  if (r == 0 || std::none_of(mask.begin(), mask.end(), [](std::uint8_t v) { return v != 0; }))
    return mask;
  cv::Mat m(static_cast<int>(camera.height), static_cast<int>(camera.width), CV_8U, mask.data());
  // OpenCV's ellipse of 2r + 1 px: a disc of radius r, reaching r + 0.25 on the diagonals.
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * r + 1, 2 * r + 1});
  cv::Mat grown;
  cv::dilate(m, grown, kernel);
  std::copy(grown.datastart, grown.dataend, mask.begin());
  return mask;
}

}  // namespace semsuper::tool
