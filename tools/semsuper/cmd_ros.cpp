// semsuper ros: the live node. Subscribes to the recording's topics (the same names and
// defaults as a bag), matches them into frames by header stamp, tracks each frame as it comes
// (dropping frames when it falls behind, and saying so on /diagnostics), and publishes the
// tracked points, the model and the status; the tool's pose through tf2 with --kinematics.
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <deque>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "commands.h"
#include "node_params.h"
#include "render_output.h"
#include "segmentation_options.h"
#include "semsuper/engine/context.h"
#include "semsuper/io/error.h"
#include "semsuper/io/json_writer.h"
#include "semsuper/io/tracks.h"
#include "semsuper/rosio/bag.h"
#include "semsuper/rosio/messages.h"
#include "semsuper/rosio/node_io.h"
#include "semsuper/rosio/sync.h"
#include "semsuper/tool/tool_model.h"
#include "stereo_options.h"
#include "tool_tracking.h"
#include "track_input.h"
#include "tracking.h"

namespace semsuper::tools {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

volatile std::sig_atomic_t g_ros_stop = 0;
extern "C" void on_ros_stop(int) {
  g_ros_stop = 1;
}

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

struct Stamped {
  double stamp_s = 0;
  rosio::DecodedImage image;
};

// A left image waiting for its partners.
struct PendingFrame {
  std::int64_t id = 0;
  Stamped left;
  Clock::time_point arrived;
};

struct ReadyFrame {
  std::int64_t id = 0;
  Stamped left;
  std::optional<Stamped> right, depth, segmentation;
  std::map<std::string, double> joints;
  Clock::time_point arrived;
};

// Messages as they arrive (callbacks on the spinner thread), matched into frames for the
// tracking loop (main thread): a left image is complete when every used image stream has a
// message within the tolerance; it is dropped when a stream has moved past it without one, when
// it waited longer than `wait_s`, or (with dropping on) when a newer frame is complete.
class LiveMatcher {
 public:
  LiveMatcher(double tolerance_s, double wait_s, bool drop_when_behind)
      : tolerance_s_(tolerance_s), wait_s_(wait_s), drop_(drop_when_behind) {}

  void use_stream(const std::string& role) { images_[role]; }
  void add_left(double stamp, rosio::DecodedImage image) {
    std::lock_guard lock(mutex_);
    pending_.push_back({next_id_++, {stamp, std::move(image)}, Clock::now()});
    changed_.notify_one();
  }
  void add_image(const std::string& role, double stamp, rosio::DecodedImage image) {
    std::lock_guard lock(mutex_);
    auto& q = images_[role];
    q.push_back({stamp, std::move(image)});
    if (q.size() > (drop_ ? 64u : 100000u)) q.pop_front();
    changed_.notify_one();
  }
  void add_joints(double stamp, rosio::JointData j) {
    std::lock_guard lock(mutex_);
    joints_.emplace_back(stamp, std::move(j));
    if (joints_.size() > 2000) joints_.pop_front();
  }
  std::int64_t received() const {
    std::lock_guard lock(mutex_);
    return next_id_;
  }

  /// The next frame to track, waiting up to `timeout`; drops (with their reasons) go to
  /// `dropped`.
  std::optional<ReadyFrame> take(std::chrono::milliseconds timeout,
                                 std::vector<std::pair<std::int64_t, std::string>>& dropped) {
    std::unique_lock lock(mutex_);
    const auto until = Clock::now() + timeout;
    for (;;) {
      if (auto f = try_take(dropped)) return f;
      if (changed_.wait_until(lock, until) == std::cv_status::timeout) return try_take(dropped);
    }
  }

 private:
  // Nearest message of a queue to t within the tolerance; `past` set when the queue holds a
  // message later than t + tolerance (no later one can match).
  std::optional<std::size_t> match(const std::deque<Stamped>& q, double t, bool& past) const {
    std::optional<std::size_t> best;
    double gap = tolerance_s_;
    past = false;
    for (std::size_t k = 0; k < q.size(); ++k) {
      const double d = std::abs(q[k].stamp_s - t);
      if (d <= gap) {
        gap = d;
        best = k;
      }
      if (q[k].stamp_s > t + tolerance_s_) past = true;
    }
    return best;
  }

  std::optional<ReadyFrame> try_take(std::vector<std::pair<std::int64_t, std::string>>& dropped) {
    std::optional<std::size_t> chosen;
    for (std::size_t i = 0; i < pending_.size(); ++i) {
      const auto& p = pending_[i];
      bool complete = true, hopeless = false;
      std::string why;
      for (const auto& [role, q] : images_) {
        bool past = false;
        if (!match(q, p.left.stamp_s, past)) {
          complete = false;
          if (past) {
            hopeless = true;
            why = "no " + role + " within the tolerance";
          }
        }
      }
      if (!complete && !hopeless &&
          std::chrono::duration<double>(Clock::now() - p.arrived).count() > wait_s_) {
        hopeless = true;
        why = "its partners did not arrive within " + std::to_string(wait_s_) + " s";
      }
      if (hopeless) {
        dropped.emplace_back(p.id, why);
        pending_.erase(pending_.begin() + static_cast<std::ptrdiff_t>(i));
        --i;
        continue;
      }
      if (complete) {
        chosen = i;
        if (!drop_) break;  // every frame, in order
      } else if (!drop_) {
        break;  // in order: wait for this one
      }
    }
    if (!chosen) return std::nullopt;
    // Older pending frames than the chosen one are behind: dropped (only with dropping on).
    for (std::size_t i = 0; i < *chosen; ++i)
      dropped.emplace_back(pending_[i].id, "the tracker was behind");
    ReadyFrame f;
    f.id = pending_[*chosen].id;
    f.left = std::move(pending_[*chosen].left);
    f.arrived = pending_[*chosen].arrived;
    pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(*chosen) + 1);
    const double t = f.left.stamp_s;
    for (auto& [role, q] : images_) {
      bool past = false;
      const auto k = match(q, t, past);
      Stamped s = q[*k];
      if (role == "right")
        f.right = std::move(s);
      else if (role == "depth")
        f.depth = std::move(s);
      else
        f.segmentation = std::move(s);
      // Messages before the frame's can match no later frame.
      while (!q.empty() && q.front().stamp_s < t - tolerance_s_) q.pop_front();
    }
    for (const auto& [stamp, j] : joints_)
      if (std::abs(stamp - t) <= tolerance_s_)
        for (std::size_t k = 0; k < j.names.size() && k < j.positions.size(); ++k)
          f.joints[j.names[k]] = j.positions[k];
    return f;
  }

  double tolerance_s_, wait_s_;
  bool drop_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<PendingFrame> pending_;
  std::map<std::string, std::deque<Stamped>> images_;
  std::deque<std::pair<double, rosio::JointData>> joints_;
  std::int64_t next_id_ = 0;
};

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, sep);)
    if (!item.empty()) out.push_back(item);
  return out;
}

double median_of(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// Points added while running (~add_points): each binds, after the next tracked frame, to the
// surfel seen at its pixel (Tracker::bind, as a ground-truth point binds) and is then predicted
// as the --tracks points are: its surfel's projection plus the sub-pixel offset it had when
// bound. add() runs on the spinner thread, the rest on the tracking loop's.
class AddedPoints {
 public:
  explicit AddedPoints(std::uint32_t first_id) : next_id_(first_id) {}
  void add(float u, float v) {
    std::lock_guard lock(mutex_);
    pending_.emplace_back(u, v);
  }
  /// Binds the pending points to `tr`'s model after frame `frame` was tracked; one line per
  /// point for the log (added, or why not).
  std::vector<std::string> bind(const tracker::Tracker& tr, const io::CameraInfo& cam,
                                std::int64_t frame) {
    std::vector<glm::vec2> px;
    {
      std::lock_guard lock(mutex_);
      px.swap(pending_);
    }
    std::vector<std::string> lines;
    std::vector<glm::vec2> inside;
    char buf[160];
    for (const auto& p : px) {
      if (p.x >= 0 && p.y >= 0 && p.x < static_cast<float>(cam.width) &&
          p.y < static_cast<float>(cam.height)) {
        inside.push_back(p);
        continue;
      }
      std::snprintf(buf, sizeof buf, "~add_points: (%.2f, %.2f) lies outside the %ux%u image", p.x,
                    p.y, cam.width, cam.height);
      lines.emplace_back(buf);
    }
    if (inside.empty()) return lines;
    const auto ids = tr.bind(inside, 0.01f * tr.params().scene_scale);
    const auto at_bind = tr.project(ids);
    for (std::size_t k = 0; k < ids.size(); ++k) {
      if (ids[k] < 0 || !at_bind[k]) {
        std::snprintf(buf, sizeof buf, "~add_points: no surfel at (%.2f, %.2f) on frame %lld",
                      inside[k].x, inside[k].y, static_cast<long long>(frame));
        lines.emplace_back(buf);
        continue;
      }
      points_.push_back({next_id_++, ids[k], inside[k] - *at_bind[k]});
      std::snprintf(buf, sizeof buf, "point %u added at (%.2f, %.2f) on frame %lld",
                    points_.back().id, inside[k].x, inside[k].y, static_cast<long long>(frame));
      lines.emplace_back(buf);
    }
    return lines;
  }
  /// The added points' pixels after a tracked frame (invisible where the surfel does not
  /// project); their surfels in `surfels`, for the caller's x y z.
  std::vector<rosio::PublishedPoint> predict(const tracker::Tracker& tr,
                                             std::vector<std::int64_t>& surfels) const {
    surfels.clear();
    for (const auto& p : points_) surfels.push_back(p.surfel);
    const auto now = tr.project(surfels);
    std::vector<rosio::PublishedPoint> out;
    for (std::size_t k = 0; k < points_.size(); ++k) {
      rosio::PublishedPoint q;
      q.id = points_[k].id;
      if (now[k]) {
        q.u = now[k]->x + points_[k].offset.x;
        q.v = now[k]->y + points_[k].offset.y;
        q.visible = true;
      }
      out.push_back(q);
    }
    return out;
  }

 private:
  struct Point {
    std::uint32_t id;
    std::int64_t surfel;
    glm::vec2 offset;
  };
  std::mutex mutex_;
  std::vector<glm::vec2> pending_;
  std::vector<Point> points_;
  std::uint32_t next_id_;
};

// The tracker's parameters: the command line's, then the node's private ROS parameters, which
// also set the tool filter's (tool.*) and the stereo matcher's (stereo.*) over `tool` and
// `sgbm` (node_params.h).
tracker::TrackerParams node_params(const cli::Args& args, const rosio::RosNode& node,
                                   std::string& method, tool::ToolFilterParams& tool,
                                   stereo::SgbmParams& sgbm) {
  method = method_from(args);
  auto p = tracker_params_from(args);
  apply_node_parameters(node.private_parameters(), p, tool, sgbm);
  return p;
}

// The bag's default topics as relative names: resolved in the node's namespace (the same names
// in the root one), so that `__ns:=` and a launch file's <group ns> move them; remapping applies
// to either form.
rosio::Topics node_topics() {
  rosio::Topics t;
  for (auto* name : {&t.left, &t.right, &t.left_info, &t.right_info, &t.depth, &t.segmentation})
    if (!name->empty() && name->front() == '/') name->erase(0, 1);
  for (auto& j : t.joints)
    if (!j.empty() && j.front() == '/') j.erase(0, 1);
  return t;
}

int run_ros(const cli::Args& args) {
  if (args.flag("help-params")) {
    std::printf("%s", params_help(args).c_str());
    return cli::kOk;
  }
  if (!args.positionals().empty())
    throw cli::UsageError("semsuper ros takes no positional argument");
  const rosio::Topics defaults = node_topics();
  const auto topic = [&](const char* option, const std::string& fallback) {
    return args.get_or(option, fallback);
  };
  const std::string left = topic("left-topic", defaults.left);
  const std::string right = topic("right-topic", "");
  const std::string left_info = topic("camera-info-topic", defaults.left_info);
  const std::string right_info = topic("right-camera-info-topic", defaults.right_info);
  const std::string depth_topic = topic("depth-topic", defaults.depth);
  const std::string seg_topic = topic("segmentation-topic", "");
  std::vector<std::string> joint_topics;
  if (args.get("kinematics")) {
    std::string d;
    for (const auto& j : defaults.joints) d += (d.empty() ? "" : ",") + j;
    joint_topics = split(topic("joints-topic", d), ',');
  }
  const double tolerance = args.get_double("sync-tolerance", 0.015);
  if (!(tolerance > 0)) throw cli::UsageError("--sync-tolerance must be positive");
  const auto drop = args.get_or("drop", "on");
  if (drop != "on" && drop != "off") throw cli::UsageError("--drop takes on or off");
  const auto max_frames = args.get_int("frames", 0);
  const auto model_every = args.get_int("model-every", 5);
  const auto model_points = static_cast<std::size_t>(args.get_int("model-points", 20000));
  const std::string frame_id = args.get_or("frame-id", "camera");
  const std::string depth_mode = depth_topic.empty() ? "stereo" : "dataset";
  // The command line's, checked before the node waits for a master; ROS parameters go over them.
  auto sgbm = sgbm_params_from(args);
  auto tool_params = tool_params_from(args);
  io::ClassTable classes = io::default_classes();
  if (const auto c = args.get("classes")) classes = io::read_class_table(*c);
  std::optional<io::CameraInfo> camera;
  if (const auto c = args.get("camera")) camera = io::read_camera_file(*c);
  std::optional<io::Tracks> gt;
  if (const auto t = args.get("tracks")) gt = io::read_tracks(*t);
  std::optional<fs::path> out;
  if (const auto o = args.get("out")) out = *o;
  const auto render_every = args.get_int("render-every", 1);
  if (render_every < 0) throw cli::UsageError("--render-every must be 0 (never) or more");
  const auto orbit_yaw = static_cast<float>(args.get_double("orbit-yaw", 35.0));
  const auto orbit_pitch = static_cast<float>(args.get_double("orbit-pitch", 20.0));
  if (std::abs(orbit_pitch) >= 89.0f) throw cli::UsageError("--orbit-pitch must be within +-89");
  // Added points take ids after the ground truth's.
  std::uint32_t first_added_id = 0;
  if (gt) {
    first_added_id = static_cast<std::uint32_t>(gt->point_count);
    for (const auto id : gt->point_ids)
      first_added_id = std::max(first_added_id, static_cast<std::uint32_t>(id + 1));
  }
  AddedPoints added(first_added_id);

  // Declared before the node: its callbacks (on the spinner thread) fill them until it is gone.
  // Camera infos arrive on their own topics; the first one fixes the camera.
  std::mutex info_mutex;
  std::optional<rosio::CameraInfoData> left_ci, right_ci;
  LiveMatcher matcher(tolerance, args.get_double("wait", 1.0), drop == "on");
  rosio::RosNode node(args.get_or("node-name", "semsuper"), args.ros_arguments(),
                      args.get_double("master-timeout", 10));
  std::string method;
  const auto params = node_params(args, node, method, tool_params, sgbm);
  engine::Context context(context_options(args));
  const std::uint32_t C = static_cast<std::uint32_t>(classes.size());

  if (!right.empty()) matcher.use_stream("right");
  if (!depth_topic.empty()) matcher.use_stream("depth");
  if (!seg_topic.empty()) matcher.use_stream("segmentation");
  const std::uint32_t queue = drop == "on" ? 4 : 1000;  // off: every frame of a replay
  node.on_image(
      left, [&](double s, rosio::DecodedImage im) { matcher.add_left(s, std::move(im)); }, queue);
  if (!right.empty())
    node.on_image(
        right,
        [&](double s, rosio::DecodedImage im) { matcher.add_image("right", s, std::move(im)); },
        queue);
  if (!depth_topic.empty())
    node.on_image(
        depth_topic,
        [&](double s, rosio::DecodedImage im) { matcher.add_image("depth", s, std::move(im)); },
        queue);
  if (!seg_topic.empty())
    node.on_image(
        seg_topic,
        [&](double s, rosio::DecodedImage im) {
          matcher.add_image("segmentation", s, std::move(im));
        },
        queue);
  if (!camera) {
    node.on_camera_info(left_info, [&](rosio::CameraInfoData c) {
      std::lock_guard lock(info_mutex);
      if (!left_ci) left_ci = c;
    });
    if (!right.empty())
      node.on_camera_info(right_info, [&](rosio::CameraInfoData c) {
        std::lock_guard lock(info_mutex);
        if (!right_ci) right_ci = c;
      });
  }
  for (const auto& j : joint_topics)
    node.on_joints(j, [&](double s, rosio::JointData d) { matcher.add_joints(s, std::move(d)); });
  node.on_add_point([&](double, float u, float v) { added.add(u, v); });
  node.advertise();
  struct sigaction a {};
  a.sa_handler = on_ros_stop;
  sigemptyset(&a.sa_mask);
  a.sa_flags = SA_RESETHAND;
  sigaction(SIGINT, &a, nullptr);
  sigaction(SIGTERM, &a, nullptr);
  node.start();
  // The names as resolved (namespace, remappings), and the ROS parameters that were applied.
  std::string ros_params;
  for (const auto& [key, value] : node.private_parameters())
    ros_params += (ros_params.empty() ? ", ROS parameters " : " ") + key + "=" + value;
  const auto named = [&](const char* role, const std::string& t) {
    return t.empty() ? std::string() : ", " + std::string(role) + " " + node.resolve(t);
  };
  std::printf("semsuper ros: node %s%s%s%s%s, method %s%s, device %s; waiting for frames\n",
              node.name().c_str(), named("left", left).c_str(), named("right", right).c_str(),
              named("depth", depth_topic).c_str(), named("segmentation", seg_topic).c_str(),
              method.c_str(), ros_params.c_str(), context.info().name.c_str());
  std::fflush(stdout);

  const auto segmenter = segmentation_from(args, classes);
  // The run (pipeline::Run, as `track` steps it), opened on the first frame: its source is the
  // camera, the classes and the ground truth; the frames come from the topics.
  io::FrameSource live;
  std::unique_ptr<Run> run;
  tracker::Tracker* tr = nullptr;
  std::optional<stereo::StereoDepth> stereo_matcher;
  std::optional<ToolRun> tool_run;
  std::optional<PanelRenderer> panels;
  io::CameraInfo cam;
  std::vector<double> latency_ms, track_ms;
  std::size_t tracked = 0, dropped_total = 0, failed = 0;
  std::vector<std::pair<std::int64_t, std::string>> dropped;
  auto last_status = Clock::now();
  // Until the first frame is tracked, a line on stderr every few seconds says what the node waits
  // for: a node that tracks nothing must not look like one that works.
  auto last_said = Clock::now();
  const auto say_waiting = [&](const std::string& what) {
    if (tr || ms_since(last_said) < 5000) return;
    const auto received = static_cast<long long>(matcher.received());
    std::fprintf(stderr, "semsuper ros: waiting for %s; %lld frame%s received, none tracked\n",
                 what.c_str(), received, received == 1 ? "" : "s");
    last_said = Clock::now();
  };
  const auto have_camera = [&] {
    std::lock_guard lock(info_mutex);
    return camera || (left_ci && (right.empty() || !depth_topic.empty() || right_ci));
  };
  while (!g_ros_stop && node.ok() &&
         (max_frames <= 0 || static_cast<long long>(tracked) < max_frames)) {
    // The first frame needs the camera infos: frames wait for them in the matcher.
    if (!tr && !have_camera()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      if (ms_since(last_status) > 2000) {
        node.publish_status(0, 0, "waiting for the camera info on " + left_info, {});
        last_status = Clock::now();
      }
      {
        std::lock_guard lock(info_mutex);
        say_waiting("the camera info on " +
                    (left_ci ? node.resolve(right_info) + " (the right camera's)"
                             : node.resolve(left_info)) +
                    " (--camera FILE gives the camera instead)");
      }
      continue;
    }
    auto ready = matcher.take(std::chrono::milliseconds(100), dropped);
    for (const auto& [id, why] : dropped) {
      ++dropped_total;
      std::fprintf(stderr, "semsuper ros: frame %lld dropped: %s\n", static_cast<long long>(id),
                   why.c_str());
      node.publish_status(
          0, 1, "frame " + std::to_string(id) + " dropped: " + why,
          {{"frame", std::to_string(id)}, {"dropped_total", std::to_string(dropped_total)}});
    }
    dropped.clear();
    if (!ready) {
      say_waiting(matcher.received() ? "the frames' partner messages (--sync-tolerance, --wait)"
                                     : "frames on " + node.resolve(left));
      if (ms_since(last_status) > 2000) {
        node.publish_status(
            0, 0, "waiting for frames on " + left,
            {{"tracked", std::to_string(tracked)}, {"dropped", std::to_string(dropped_total)}});
        last_status = Clock::now();
      }
      continue;
    }
    const auto t0 = Clock::now();
    try {
      if (!tr) {  // the first frame: the camera (infos or --camera), the tracker, the followers
        std::lock_guard lock(info_mutex);
        if (camera) {
          cam = *camera;
        } else {
          if (!left_ci) throw std::runtime_error("no camera info on " + left_info + " yet");
          cam = rosio::camera_from_info(*left_ci, right_ci ? &*right_ci : nullptr);
        }
        if (depth_mode == "stereo") {
          if (right.empty() || !cam.baseline_m)
            throw cli::UsageError(
                "without a depth topic the node needs --right-topic and a right "
                "camera info (or --camera with baseline_m) for stereo depth");
          auto calib = stereo::calibration_from_camera(cam, left_info);
          if (left_ci && right_ci)
            calib.disparity_offset_px = rosio::disparity_offset_px(*left_ci, *right_ci);
          stereo_matcher.emplace(std::move(calib), sgbm);
        }
        if (const auto k = args.get("kinematics")) {
          tool_run.emplace(tool::read_tool_setup(*k), cam, classes, tool_params);
        }
        live.camera = cam;
        live.classes = classes;
        live.ground_truth = gt;
        TrackingControl control;
        control.tool = tool_run ? &*tool_run : nullptr;
        run = std::make_unique<Run>(context, live, params, control);
        tr = &run->frame_tracker().tracker();
      }
      io::Frame f;
      f.id = ready->id;
      const auto size_ok = [&](const rosio::DecodedImage& d, const std::string& what) {
        if (static_cast<std::uint32_t>(d.mat.cols) != cam.width ||
            static_cast<std::uint32_t>(d.mat.rows) != cam.height)
          throw std::runtime_error(what + " is " + std::to_string(d.mat.cols) + "x" +
                                   std::to_string(d.mat.rows) + ", the camera " +
                                   std::to_string(cam.width) + "x" + std::to_string(cam.height));
      };
      size_ok(ready->left.image, left);
      f.rgb = rosio::to_rgb(ready->left.image);
      if (ready->right) {
        size_ok(ready->right->image, right);
        f.right = rosio::to_rgb(ready->right->image);
      }
      if (ready->depth) {
        size_ok(ready->depth->image, depth_topic);
        f.depth_m = rosio::to_depth_m(ready->depth->image, cam.depth_scale_m);
      }
      if (ready->segmentation) {
        size_ok(ready->segmentation->image, seg_topic);
        rosio::to_semantics(ready->segmentation->image, C, f);
      }
      if (segmenter) segmenter->apply(f);  // replaces the segmentation topic's
      if (stereo_matcher) stereo_matcher->process(f, classes, left);
      if (f.depth_m.empty()) f.depth_m.assign(std::size_t{cam.width} * cam.height, 0.0f);
      // The tool first, as in `semsuper track` (the run's tool stage): filtered on this frame's
      // joint states, its silhouette keeps it out of the tissue where the frame has no
      // segmentation (auto).
      if (tool_run) {
        const auto& names = tool_run->kinematics().readings.joint_names;
        std::vector<double> q;
        for (const auto& n : names)
          if (const auto it = ready->joints.find(n); it != ready->joints.end())
            q.push_back(it->second);
        // A NaN / inf joint reading skips the tool for this frame (as a bag's does), said once.
        const bool finite =
            std::all_of(q.begin(), q.end(), [](double v) { return std::isfinite(v); });
        if (!finite)
          io::warn_once("ros-nan-joint", "a joint state holds NaN or inf (first at frame " +
                                             std::to_string(f.id) +
                                             "): the tool is not tracked on such frames");
        if (finite && q.size() == names.size()) tool_run->add_readings(f.id, q);
      }
      const FrameHookData& report = run->step(f);
      const tracker::FrameResult& result = *report.result;
      track_ms.push_back(ms_since(t0));
      ++tracked;
      // The points: the ground truth's, bound and predicted as `track` does, on its labelled
      // frames; the added ones on every frame.
      std::vector<rosio::PublishedPoint> points;
      const auto snap = tr->snapshot();
      const auto ids = tr->surfel_ids();
      const auto place = [&](std::int64_t b, rosio::PublishedPoint& q) {  // its surfel, x y z
        const auto it = std::lower_bound(ids.begin(), ids.end(), b);
        if (b >= 0 && it != ids.end() && *it == b) {
          const auto& pos = snap.positions[static_cast<std::size_t>(it - ids.begin())];
          q.x = pos.x, q.y = pos.y, q.z = pos.z;
        }
      };
      const TrackFollower* follower = run->follower();
      const bool labelled = !report.truth.empty();
      if (labelled) {
        const auto& pred = follower->predicted();
        const std::size_t row = pred.frame_ids.size() - 1;
        for (std::size_t p = 0; p < pred.point_count; ++p) {
          const auto& e = pred.at(row, p);
          rosio::PublishedPoint q;
          q.id = static_cast<std::uint32_t>(
              pred.point_ids.empty() ? p : static_cast<std::size_t>(pred.point_ids[p]));
          q.u = static_cast<float>(e.x);
          q.v = static_cast<float>(e.y);
          q.visible = e.visible;
          place(follower->bound()[p], q);
          points.push_back(q);
        }
      }
      for (const auto& line : added.bind(*tr, cam, f.id)) {
        std::printf("semsuper ros: %s\n", line.c_str());
        std::fflush(stdout);
      }
      std::vector<std::int64_t> added_surfels;
      auto more = added.predict(*tr, added_surfels);
      for (std::size_t k = 0; k < more.size(); ++k) {
        place(added_surfels[k], more[k]);
        points.push_back(more[k]);
      }
      if (labelled || !more.empty()) node.publish_points(ready->left.stamp_s, frame_id, points);
      if (model_every > 0 && (tracked - 1) % static_cast<std::size_t>(model_every) == 0) {
        std::vector<rosio::ModelPoint> model;
        const std::size_t step = std::max<std::size_t>(
            1, (snap.size() + model_points - 1) / std::max<std::size_t>(1, model_points));
        const std::uint32_t G = snap.class_groups;
        for (std::size_t i = 0; i < snap.size(); i += step) {
          rosio::ModelPoint m;
          m.x = snap.positions[i].x, m.y = snap.positions[i].y, m.z = snap.positions[i].z;
          const auto u8 = [](float v) {
            return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
          };
          m.r = u8(snap.colours[i].r), m.g = u8(snap.colours[i].g), m.b = u8(snap.colours[i].b);
          float best = -1;
          for (std::uint32_t k = 0; k < 4 * G && k < C; ++k)
            if (const float v = snap.scores[i * G + k / 4][static_cast<int>(k % 4)]; v > best) {
              best = v;
              m.label = static_cast<std::uint8_t>(k);
            }
          model.push_back(m);
        }
        node.publish_model(ready->left.stamp_s, frame_id, model);
      }
      if (tool_run) {  // the filtered tool tip on tf2
        if (const tool::ToolPose* filtered = tool_run->filtered_pose(f.id)) {
          const auto& pose = *filtered;
          std::array<double, 16> T{};
          const auto& last = pose.T_camera_joint.back().matrix();
          for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c) T[static_cast<std::size_t>(r * 4 + c)] = last(r, c);
          T[3] = pose.tip_camera_m.x(), T[7] = pose.tip_camera_m.y(), T[11] = pose.tip_camera_m.z();
          node.publish_transform(ready->left.stamp_s, frame_id, "semsuper_tool_tip", T);
        }
      }
      // The panel of `track --render`, while ~panel has a subscriber.
      if (render_every > 0 && (tracked - 1) % static_cast<std::size_t>(render_every) == 0 &&
          node.panel_wanted()) {
        if (!panels) panels.emplace(context, cam, classes, orbit_yaw, orbit_pitch);
        FrameHookData h = report;
        h.index = tracked - 1;
        std::optional<tracker::SurfelArrays> tool_surfels;
        if (tool_run) tool_surfels = tool_run->surfels(f.id, tracker::class_groups_for(C));
        const auto images = panels->render(h, tool_surfels ? &*tool_surfels : nullptr);
        cv::Mat rgb;
        cv::cvtColor(images.panel, rgb, cv::COLOR_BGR2RGB);
        node.publish_panel(ready->left.stamp_s, frame_id, rgb);
      }
      const double latency = ms_since(ready->arrived);
      latency_ms.push_back(latency);
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.1f", latency);
      std::vector<std::pair<std::string, std::string>> values = {
          {"frame", std::to_string(f.id)},
          {"status", frame_status(result)},
          {"latency_ms", buf},
          {"tracked", std::to_string(tracked)},
          {"dropped", std::to_string(dropped_total)},
          {"surfels", std::to_string(result.surfels)}};
      for (const auto& [k, v] : result.wall_ms) {
        std::snprintf(buf, sizeof buf, "%.1f", v);
        values.emplace_back("wall_ms." + k, buf);
      }
      node.publish_status(ready->left.stamp_s, 0,
                          "frame " + std::to_string(f.id) + " " + frame_status(result), values);
      last_status = Clock::now();
    } catch (const cli::UsageError&) {
      throw;
    } catch (const std::exception& e) {
      ++failed;
      std::fprintf(stderr, "semsuper ros: frame %lld not tracked: %s\n",
                   static_cast<long long>(ready->id), e.what());
      node.publish_status(ready->left.stamp_s, 2, std::string("frame not tracked: ") + e.what(),
                          {{"frame", std::to_string(ready->id)}});
      if (!tr) continue;
    }
  }
  auto sorted = latency_ms;
  std::sort(sorted.begin(), sorted.end());
  const double med = median_of(latency_ms), worst = sorted.empty() ? std::nan("") : sorted.back();
  if (latency_ms.empty())  // no time per frame, not "nan ms"
    std::printf("semsuper ros: %zu frames tracked, %zu dropped, %zu failed, of %lld received\n",
                tracked, dropped_total, failed, static_cast<long long>(matcher.received()));
  else
    std::printf(
        "semsuper ros: %zu frames tracked, %zu dropped, %zu failed, of %lld received; latency "
        "per frame (left image received -> published) median %.1f ms, worst %.1f ms; "
        "tracking median %.1f ms\n",
        tracked, dropped_total, failed, static_cast<long long>(matcher.received()), med, worst,
        median_of(track_ms));
  std::fflush(stdout);
  if (out) {
    std::error_code ec;
    fs::create_directories(*out, ec);
    io::JsonWriter j;
    j.begin_object().key("frames_tracked").value(static_cast<std::uint64_t>(tracked));
    j.key("frames_dropped").value(static_cast<std::uint64_t>(dropped_total));
    j.key("frames_received").value(static_cast<std::int64_t>(matcher.received()));
    j.key("median_latency_ms").value(med).key("worst_latency_ms").value(worst);
    j.key("median_track_ms").value(median_of(track_ms));
    j.key("device").value(context.info().name).key("method").value(method);
    j.key("latency_ms").begin_array();
    for (const double v : latency_ms) j.value(v);
    j.end_array().end_object();
    io::write_text_file(*out / "live.json", j.str() + "\n");
    // The run's report as `track` writes it: per-frame statuses, costs and timings, the medians,
    // the tracks and their scores, the parameters used.
    if (run) {
      const auto report = run->finish(g_ros_stop ? RunEnd::interrupted : RunEnd::complete);
      write_run_summary(*out / "summary.json", report, method, context, params);
      if (report.predicted) io::write_tracks_json(*out / "tracks.json", *report.predicted);
    }
  }
  if (tracked == 0) {  // a node that tracked nothing failed, whatever stopped it
    std::string why;
    if (!have_camera())
      why = "no camera info arrived on " + node.resolve(left_info) +
            (right.empty() || !depth_topic.empty() ? std::string()
                                                   : " and " + node.resolve(right_info)) +
            " (--camera FILE gives the camera instead)";
    else if (matcher.received() == 0)
      why = "no image arrived on " + node.resolve(left);
    else
      why = std::to_string(dropped_total) + " dropped, " + std::to_string(failed) +
            " failed (see above)";
    std::fprintf(stderr, "semsuper ros: error: no frame was tracked of %lld received: %s\n",
                 static_cast<long long>(matcher.received()), why.c_str());
    return cli::kFailure;
  }
  return cli::kOk;
}

}  // namespace

Command ros_command() {
  std::vector<cli::Option> options;
  const rosio::Topics relative = node_topics();
  std::string joints;
  for (const auto& j : relative.joints) joints += (joints.empty() ? "" : ",") + j;
  for (auto& o : bag_options()) {
    if (o.name == "left-topic") o.default_value = relative.left;
    if (o.name == "camera-info-topic") o.default_value = relative.left_info;
    if (o.name == "right-camera-info-topic") o.default_value = relative.right_info;
    if (o.name == "depth-topic") o.default_value = relative.depth;
    if (o.name == "joints-topic") o.default_value = joints;
    if (o.name == "right-topic" || o.name == "segmentation-topic") o.default_value = "none";
    if (o.name == "joints-topic") o.help += "; read with --kinematics";
    if (o.name == "tracks")
      o.help =
          "ground-truth tracks whose frame ids count the left images received (from 0): their "
          "points are bound and published as `track` follows them";
    if (o.name != "rectify") options.push_back(o);
  }
  options.insert(
      options.end(),
      {{"camera", "FILE", "camera file instead of the camera infos", ""},
       {"drop", "on|off",
        "on: when frames arrive faster than they are tracked, track the newest and "
        "drop the older ones (reported on /diagnostics); off: track every frame",
        "on"},
       {"wait", "S", "drop a left image whose partners have not arrived after S seconds", "1"},
       {"frames", "N", "exit after N tracked frames (0: run until SIGINT)", "0"},
       {"model-every", "N", "publish the model (~model) every N tracked frames (0: never)", "5"},
       {"model-points", "N", "at most N surfels in ~model (evenly subsampled)", "20000"},
       {"render-every", "N",
        "publish ~panel (sensor_msgs/Image rgb8: the panel of track --render) every N tracked "
        "frames while it has a subscriber; 0: never",
        "1"},
       {"orbit-yaw", "DEG", "the panel's virtual camera: turn around the model", "35"},
       {"orbit-pitch", "DEG", "the panel's virtual camera: tilt", "20"},
       {"frame-id", "NAME", "the camera's tf frame in the published headers", "camera"},
       {"node-name", "NAME", "the ROS node name (__name:=NAME does the same)", "semsuper"},
       {"master-timeout", "S", "wait this long for the ROS master", "10"},
       {"out", "DIR", "at exit, write live.json (latencies) and tracks.json there", ""}});
  for (auto& o : tracker_options()) options.push_back(o);
  for (auto& o : stereo_options()) options.push_back(o);
  for (auto& o : segmentation_options()) options.push_back(o);
  for (auto& o : tool_options()) options.push_back(o);
  for (auto& o : cli::device_options()) options.push_back(o);
  cli::CommandSpec spec{
      "ros",
      "the live ROS 1 node: track frames as they are published",
      "semsuper ros [options] [ROS remappings: from:=to __name:=N __ns:=NS _param:=value ...]"
      "   (ROS_MASTER_URI names the master)",
      "Subscribes to the left image (and right, depth, segmentation, camera info, joint "
      "states), matches them by header stamp within --sync-tolerance, tracks each frame and "
      "publishes ~points (sensor_msgs/PointCloud2: x y z in the camera frame, u v pixels, "
      "id, visible; with --tracks), ~markers (visualization_msgs/MarkerArray), ~model "
      "(PointCloud2 x y z rgb label, every --model-every frames), ~panel (sensor_msgs/Image "
      "rgb8, the panel of track --render, every --render-every frames while subscribed), "
      "~status and /diagnostics (diagnostic_msgs: frame, status, latency, timings, drops) "
      "and, with --kinematics, the tool tip through tf2 (semsuper_tool_tip). Points to "
      "follow may be added while it runs: a geometry_msgs/PointStamped on ~add_points with "
      "x, y the pixel u, v binds on the next tracked frame to the surfel seen there and is "
      "published on ~points from then on, with the next free id. Tracker parameters may "
      "also be ROS parameters of the node, by the dotted names of "
      "--help-params with '/' for '.' "
      "(rosparam set /semsuper/solver/arap_weight 5, or a rosparam YAML of nested groups "
      "under the node's name, or _solver/arap_weight:=5), applied after the command line; "
      "so are the tool filter's and the stereo matcher's options, as tool/NAME and "
      "stereo/NAME (tool/particles, stereo/num_disparities; docs/ros.md lists them). "
      "The input topics are relative names (remap them with from:=to, or move them with "
      "__ns:=), the outputs private (~points: /NAME/points). Arguments holding ':=' are ROS "
      "remappings, passed to ros::init as roslaunch and rosrun pass them. SIGINT ends the "
      "node.",
      options,
      0};
  spec.ros_arguments = true;
  return {std::move(spec), run_ros};
}

}  // namespace semsuper::tools
