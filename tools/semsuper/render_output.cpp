#include "render_output.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <sys/statvfs.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"

namespace semsuper::tools {

namespace fs = std::filesystem;

namespace {

io::ImageF rgb_image(const tracker::SplatImages& s, const std::vector<glm::vec4>& v) {
  io::ImageF img{s.width, s.height, 3, {}};
  img.pixels.reserve(v.size() * 3);
  for (const auto& p : v) img.pixels.insert(img.pixels.end(), {p.r, p.g, p.b});
  return img;
}

io::ImageF plane(const tracker::SplatImages& s, std::vector<float> v) {
  return io::ImageF{s.width, s.height, 1, std::move(v)};
}

cv::Mat to_bgr(const io::ImageF& img) {
  cv::Mat m(static_cast<int>(img.height), static_cast<int>(img.width), CV_8UC3);
  for (std::uint32_t y = 0; y < img.height; ++y)
    for (std::uint32_t x = 0; x < img.width; ++x) {
      auto& px = m.at<cv::Vec3b>(static_cast<int>(y), static_cast<int>(x));
      for (int c = 0; c < 3; ++c) {
        const float v = img.at(x, y, img.channels == 1 ? 0 : static_cast<std::uint32_t>(c));
        px[2 - c] = static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
      }
    }
  return m;
}

io::ImageF from_bgr(const cv::Mat& m) {
  io::ImageF img{static_cast<std::uint32_t>(m.cols), static_cast<std::uint32_t>(m.rows), 3, {}};
  img.pixels.reserve(static_cast<std::size_t>(m.cols) * m.rows * 3);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) {
      const auto& px = m.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) img.pixels.push_back(px[2 - c] / 255.0f);
    }
  return img;
}

void caption(cv::Mat& tile, const std::string& text) {
  const double scale = std::max(0.35, tile.cols / 900.0);
  const int thick = std::max(1, static_cast<int>(std::lround(scale * 1.5)));
  cv::putText(tile, text, {8, static_cast<int>(22 * scale) + 4}, cv::FONT_HERSHEY_SIMPLEX, scale,
              cv::Scalar(0, 0, 0), thick + 2, cv::LINE_AA);
  cv::putText(tile, text, {8, static_cast<int>(22 * scale) + 4}, cv::FONT_HERSHEY_SIMPLEX, scale,
              cv::Scalar(255, 255, 255), thick, cv::LINE_AA);
}

}  // namespace

io::ImageF colour_of(const tracker::SplatImages& s) {
  return rgb_image(s, s.colour);
}
io::ImageF semantic_of(const tracker::SplatImages& s) {
  return rgb_image(s, s.semantic);
}

void write_render_channels(const fs::path& dir, const std::string& stem,
                           const tracker::SplatImages& s) {
  const std::size_t n = s.index.size();
  std::vector<float> normal, label(n), confidence(n), index(n);
  normal.reserve(n * 3);
  for (std::size_t i = 0; i < n; ++i) {
    const bool hit = s.index[i] != tracker::kNoSurfel;
    for (int c = 0; c < 3; ++c) normal.push_back(hit ? 0.5f * (s.normal_depth[i][c] + 1.0f) : 0.0f);
    label[i] = (hit ? s.attributes[i].x : 255.0f) / 255.0f;
    confidence[i] = hit ? s.attributes[i].y : 0.0f;
    index[i] = hit ? static_cast<float>(s.index[i]) + 1.0f : 0.0f;
  }
  io::write_image(dir / (stem + "-colour.png"), colour_of(s));
  io::write_image(dir / (stem + "-semantic.png"), semantic_of(s));
  io::write_image(dir / (stem + "-normal.png"), io::ImageF{s.width, s.height, 3, normal});
  io::write_image(dir / (stem + "-label.png"), plane(s, label), io::PixelType::u8);
  io::write_image(dir / (stem + "-depth.exr"), plane(s, s.depth));
  io::write_image(dir / (stem + "-confidence.exr"), plane(s, confidence));
  io::write_image(dir / (stem + "-index.exr"), plane(s, index));
}

struct VideoSink::Impl {
  cv::VideoWriter writer;
  std::size_t frames = 0;  // given to the writer
};

VideoSink::VideoSink(fs::path file, double fps)
    : file_(std::move(file)), fps_(fps), impl_(std::make_unique<Impl>()) {}
VideoSink::~VideoSink() {
  abandon();
}

namespace {
fs::path partial_name(const fs::path& file) {
  return file.parent_path() / ("." + file.stem().string() + ".partial.mp4");
}
}  // namespace

void VideoSink::add(const io::ImageF& rgb) {
  if (failed_) return;
  const cv::Mat m = to_bgr(rgb);
  if (!impl_->writer.isOpened()) {
    const auto dir = file_.parent_path().empty() ? fs::path(".") : file_.parent_path();
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw io::IoError(dir, "cannot create the folder: " + ec.message());
    // The partial name keeps an interrupted run from leaving a truncated video that looks done.
    const auto tmp = partial_name(file_);
    impl_->writer.open(tmp.string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps_, m.size());
    if (!impl_->writer.isOpened()) {
      std::fprintf(stderr, "semsuper: warning: OpenCV cannot write MP4 here (%s); no video\n",
                   file_.c_str());
      failed_ = true;
      return;
    }
  }
  impl_->writer.write(m);
  ++impl_->frames;
}

bool VideoSink::close() {
  if (!impl_ || !impl_->writer.isOpened()) return false;
  impl_->writer.release();
  // OpenCV's writer reports no failed write: a video that does not read back whole (a full disk
  // cuts it short of its index) never takes the final name.
  const auto tmp = partial_name(file_);
  cv::VideoCapture check(tmp.string());
  const double frames = check.isOpened() ? check.get(cv::CAP_PROP_FRAME_COUNT) : 0.0;
  check.release();
  std::error_code ec;
  if (!(frames >= static_cast<double>(impl_->frames))) {
    fs::remove(tmp, ec);
    struct statvfs s {};
    const bool full =
        ::statvfs(tmp.parent_path().c_str(), &s) == 0 && s.f_bavail * s.f_frsize < 1024 * 1024;
    throw io::IoError(
        file_, "write failed: " + (full ? std::string(std::strerror(ENOSPC))
                                        : "the video does not read back (" +
                                              std::to_string(static_cast<long long>(frames)) +
                                              " of " + std::to_string(impl_->frames) + " frames)"));
  }
  fs::rename(tmp, file_, ec);
  if (ec) throw io::IoError(file_, "cannot rename the finished video into place: " + ec.message());
  return true;
}

fs::path VideoSink::abandon() {
  if (!impl_ || !impl_->writer.isOpened()) return {};
  impl_->writer.release();
  return partial_name(file_);
}

std::vector<cli::Option> render_options() {
  return {{"render", "",
           "render every frame: the Fig. 1 panel, model, semantic and virtual views, "
           "track overlays, MP4 (into OUT/render)",
           ""},
          {"render-every", "N", "render every N-th frame only", "1"},
          {"render-video", "on|off", "also write panel.mp4 and overlay.mp4", "on"},
          {"render-views", "",
           "also the panel's model, semantic and virtual views as image sequences "
           "(OUT/render/{model,semantic,orbit})",
           ""},
          {"render-channels", "",
           "also every channel of the tracking view (depth and confidence "
           "EXR, normals, labels, surfel index)",
           ""},
          {"orbit-yaw", "DEG", "virtual camera: turn around the model", "35"},
          {"orbit-pitch", "DEG", "virtual camera: tilt", "20"}};
}

RunRenderOptions render_options_from(const cli::Args& args, const fs::path& dir) {
  RunRenderOptions o;
  o.dir = dir;
  const auto every = args.get_int("render-every", 1);
  if (every < 1) throw cli::UsageError("--render-every must be at least 1");
  o.every = static_cast<std::uint32_t>(every);
  const auto video = args.get_or("render-video", "on");
  if (video != "on" && video != "off") throw cli::UsageError("--render-video takes on or off");
  o.video = video == "on";
  o.channels = args.flag("render-channels");
  o.views = args.flag("render-views");
  o.orbit_yaw_deg = static_cast<float>(args.get_double("orbit-yaw", o.orbit_yaw_deg));
  o.orbit_pitch_deg = static_cast<float>(args.get_double("orbit-pitch", o.orbit_pitch_deg));
  if (std::abs(o.orbit_pitch_deg) >= 89.0f)
    throw cli::UsageError("--orbit-pitch must be within +-89");
  return o;
}

struct PanelRenderer::Impl {
  io::CameraInfo camera;
  io::ClassTable classes;
  tracker::Palette palette;
  tracker::SplatRenderer renderer;
  float orbit_yaw_deg, orbit_pitch_deg;
  std::optional<tracker::RenderView> orbit;
  float depth_lo = 0, depth_hi = 0;

  Impl(engine::Context& ctx, const io::CameraInfo& cam, const io::ClassTable& cls, float yaw,
       float pitch)
      : camera(cam),
        classes(cls),
        palette(palette_of(cls)),
        renderer(ctx, cam.width, cam.height),
        orbit_yaw_deg(yaw),
        orbit_pitch_deg(pitch) {}

  cv::Mat depth_tile(const std::vector<float>& depth) {
    if (depth_hi <= depth_lo) {  // the colour range of the whole run, from its first frame
      std::vector<float> v;
      for (float z : depth)
        if (z > 0) v.push_back(z);
      std::sort(v.begin(), v.end());
      if (v.empty())
        return cv::Mat::zeros(static_cast<int>(camera.height), static_cast<int>(camera.width),
                              CV_8UC3);
      depth_lo = v[v.size() / 50];
      depth_hi = std::max(v[v.size() - 1 - v.size() / 50], depth_lo + 1e-3f);
    }
    cv::Mat grey(static_cast<int>(camera.height), static_cast<int>(camera.width), CV_8UC1);
    for (std::size_t i = 0; i < depth.size(); ++i)
      grey.data[i] = static_cast<std::uint8_t>(std::lround(
          255.0f * std::clamp((depth_hi - depth[i]) / (depth_hi - depth_lo), 0.0f, 1.0f)));
    cv::Mat out;
    cv::applyColorMap(grey, out, cv::COLORMAP_TURBO);
    for (std::size_t i = 0; i < depth.size(); ++i)
      if (!(depth[i] > 0)) out.at<cv::Vec3b>(static_cast<int>(i)) = cv::Vec3b(0, 0, 0);
    return out;
  }

  cv::Mat segmentation_tile(const io::Frame& f) {
    cv::Mat out = to_bgr(f.rgb);
    if (f.labels.empty()) return out;
    for (std::size_t i = 0; i < f.labels.size(); ++i) {
      const auto& c = palette[std::min<std::size_t>(f.labels[i], 8)];
      auto& px = out.at<cv::Vec3b>(static_cast<int>(i));
      for (int k = 0; k < 3; ++k)
        px[2 - k] = static_cast<std::uint8_t>(0.45f * px[2 - k] + 0.55f * 255.0f * c[k]);
    }
    return out;
  }

  cv::Mat overlay_tile(const FrameHookData& d) {
    cv::Mat out = to_bgr(d.frame->rgb);
    const double s = std::max(1.0, camera.width / 320.0);
    for (std::size_t p = 0; p < d.truth.size(); ++p) {
      const auto& g = d.truth[p];
      if (!g.visible || eval::is_missing(d.predicted[p])) continue;  // nothing predicted
      const cv::Point2d gp(g.x, g.y), pp(d.predicted[p].x, d.predicted[p].y);
      cv::line(out, gp, pp, cv::Scalar(0, 230, 255), 1, cv::LINE_AA);
      cv::circle(out, gp, static_cast<int>(3 * s), cv::Scalar(60, 220, 60), 1, cv::LINE_AA);
      cv::drawMarker(out, pp, cv::Scalar(60, 60, 255), cv::MARKER_CROSS, static_cast<int>(6 * s), 1,
                     cv::LINE_AA);
    }
    if (d.truth.empty())  // points of the user's choosing (track --points): no truth to join
      for (const auto& q : d.predicted)
        if (q.visible)
          cv::drawMarker(out, cv::Point2d(q.x, q.y), cv::Scalar(60, 60, 255), cv::MARKER_CROSS,
                         static_cast<int>(6 * s), 1, cv::LINE_AA);
    return out;
  }
};

PanelRenderer::PanelRenderer(engine::Context& context, const io::CameraInfo& camera,
                             const io::ClassTable& classes, float orbit_yaw_deg,
                             float orbit_pitch_deg)
    : impl_(std::make_unique<Impl>(context, camera, classes, orbit_yaw_deg, orbit_pitch_deg)) {}
PanelRenderer::~PanelRenderer() = default;

namespace {

// `extra`'s surfels after `to`'s; scores in `to`'s class groups (zero where `extra` has none).
void append_surfels(tracker::SurfelArrays& to, const tracker::SurfelArrays& extra) {
  const std::size_t n = to.size();
  to.positions.insert(to.positions.end(), extra.positions.begin(), extra.positions.end());
  to.normals.insert(to.normals.end(), extra.normals.begin(), extra.normals.end());
  to.colours.insert(to.colours.end(), extra.colours.begin(), extra.colours.end());
  to.node_ids.resize(to.positions.size(), glm::uvec4(0));
  to.weights.resize(to.positions.size(), glm::vec4(1, 0, 0, 0));
  if (to.class_groups == 0) return;
  to.scores.resize(to.positions.size() * to.class_groups, glm::vec4(0));
  for (std::size_t k = 0; k < extra.size(); ++k)
    for (std::uint32_t g = 0; g < std::min(to.class_groups, extra.class_groups); ++g)
      to.scores[(n + k) * to.class_groups + g] = extra.scores[k * extra.class_groups + g];
}

}  // namespace

PanelRenderer::Images PanelRenderer::render(const FrameHookData& d,
                                            const tracker::SurfelArrays* extra) {
  auto& m = *impl_;
  auto surfels = d.tracker->snapshot();
  const auto cam = intrinsics_of(m.camera);
  if (!m.orbit && surfels.size() > 0) {  // a virtual camera around the first model's centre
    glm::dvec3 c(0);
    for (const auto& p : surfels.positions) c += glm::dvec3(p);
    const glm::vec3 target(c / static_cast<double>(surfels.size()));
    m.orbit = tracker::RenderView::orbit(cam, target, glm::length(target), m.orbit_yaw_deg,
                                         m.orbit_pitch_deg);
  }
  if (extra && extra->size() > 0) append_surfels(surfels, *extra);
  Images out;
  out.model = m.renderer.render(surfels, tracker::RenderView{cam}, m.palette);
  out.orbit = m.orbit ? m.renderer.render(surfels, *m.orbit, m.palette) : out.model;
  // Without semantics every surfel is the 'none' class, whose headlight shading over noisy
  // normals reads as grey noise: the semantic views show the model's colour instead, and say so.
  const bool semantic = !d.frame->labels.empty() || !d.frame->probabilities.empty();
  out.semantic = semantic;
  const auto semantic_view = [&](const tracker::SplatImages& s) {
    return semantic ? semantic_of(s) : colour_of(s);
  };
  char name[32];
  std::snprintf(name, sizeof name, "%06lld", static_cast<long long>(d.id));
  out.overlay = m.overlay_tile(d);
  cv::Mat tiles[6] = {out.overlay.clone(),
                      m.depth_tile(d.frame->depth_m),
                      m.segmentation_tile(*d.frame),
                      to_bgr(colour_of(out.model)),
                      to_bgr(semantic_view(out.model)),
                      to_bgr(semantic_view(out.orbit))};
  const char* names[6] = {"input + tracks",
                          "depth",
                          semantic ? "segmentation" : "input (no semantics)",
                          "model (rendered)",
                          semantic ? "semantic rendering" : "no semantics: model colour",
                          semantic ? "virtual view" : "virtual view (colour)"};
  for (int k = 0; k < 6; ++k) caption(tiles[k], names[k]);
  caption(tiles[0], std::string("input + tracks  frame ") + name);
  cv::Mat top, bottom;
  cv::hconcat(std::vector<cv::Mat>{tiles[0], tiles[1], tiles[2]}, top);
  cv::hconcat(std::vector<cv::Mat>{tiles[3], tiles[4], tiles[5]}, bottom);
  cv::vconcat(top, bottom, out.panel);
  return out;
}

struct RunRenderer::Impl {
  RunRenderOptions options;
  PanelRenderer panels;
  VideoSink panel_video, overlay_video;
  std::size_t rendered = 0;

  Impl(engine::Context& ctx, const io::CameraInfo& cam, const io::ClassTable& cls,
       RunRenderOptions o)
      : options(std::move(o)),
        panels(ctx, cam, cls, options.orbit_yaw_deg, options.orbit_pitch_deg),
        panel_video(options.dir / "panel.mp4", 10.0),
        overlay_video(options.dir / "overlay.mp4", 10.0) {}
};

RunRenderer::RunRenderer(engine::Context& context, const io::CameraInfo& camera,
                         const io::ClassTable& classes, RunRenderOptions options)
    : impl_(std::make_unique<Impl>(context, camera, classes, std::move(options))) {}
RunRenderer::~RunRenderer() = default;

void RunRenderer::frame(const FrameHookData& d, const tracker::SurfelArrays* extra) {
  auto& m = *impl_;
  if (m.options.every > 1 && d.index % m.options.every != 0) return;
  const auto images = m.panels.render(d, extra);
  char name[32];
  std::snprintf(name, sizeof name, "%06lld", static_cast<long long>(d.id));
  const auto& dir = m.options.dir;
  // Sequences are written with fast PNG compression (zlib was a fifth of a rendered frame).
  auto sequence = [&](const char* folder, const io::ImageF& img) {
    io::write_image(dir / folder / (std::string(name) + ".png"), img, io::PixelType::u8, 2);
  };
  const auto semantic_view = [&](const tracker::SplatImages& s) {
    return images.semantic ? semantic_of(s) : colour_of(s);
  };
  if (m.options.views) {
    sequence("model", colour_of(images.model));
    sequence("semantic", semantic_view(images.model));
    sequence("orbit", semantic_view(images.orbit));
  }
  if (m.options.channels) write_render_channels(dir / "channels", name, images.model);
  const io::ImageF overlay = from_bgr(images.overlay);
  sequence("overlay", overlay);
  const io::ImageF panel_image = from_bgr(images.panel);
  sequence("panel", panel_image);
  if (m.options.video) {
    m.panel_video.add(panel_image);
    m.overlay_video.add(overlay);
  }
  ++m.rendered;
}

std::string RunRenderer::finish(bool complete) {
  auto& m = *impl_;
  const std::string frames =
      std::to_string(m.rendered) + " frames rendered to " + m.options.dir.string() +
      (m.options.views ? "/{panel,overlay,model,semantic,orbit}/" : "/{panel,overlay}/");
  if (!complete) {  // an incomplete video never takes the name of a complete one
    const auto panel = m.panel_video.abandon();
    const auto overlay = m.overlay_video.abandon();
    if (panel.empty()) return frames;
    return frames + "; the run is incomplete: videos kept as " + panel.filename().string() + ", " +
           overlay.filename().string();
  }
  const bool panel = m.panel_video.close();
  const bool video = m.overlay_video.close() && panel;
  return frames + (video ? " and panel.mp4, overlay.mp4" : "");
}

}  // namespace semsuper::tools
