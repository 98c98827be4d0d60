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

using Vec3 = Eigen::Vector3d;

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

