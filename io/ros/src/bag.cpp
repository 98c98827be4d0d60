#include "semsuper/rosio/bag.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <set>

#include "semsuper/io/error.h"
#include "semsuper/rosio/bag_file.h"
#include "semsuper/rosio/messages.h"

namespace semsuper::rosio {

namespace fs = std::filesystem;

namespace {

constexpr const char* kImage = "sensor_msgs/Image";
constexpr const char* kCompressed = "sensor_msgs/CompressedImage";
constexpr const char* kCameraInfo = "sensor_msgs/CameraInfo";
constexpr const char* kJointState = "sensor_msgs/JointState";

struct Stream {
  std::string role, topic, type;
  std::vector<double> stamps_s;  ///< per message, in record order
  bool used() const { return !topic.empty(); }
  bool compressed() const { return type == kCompressed; }
};

}  // namespace

struct BagRecording::Impl {
  fs::path file;
  RecordingOptions options;
  std::optional<BagFile> bag;
  Stream left, right, depth, segmentation;
  std::vector<Stream> joints;
  io::CameraInfo camera;
  double disparity_offset = 0;
  std::optional<Rectifier> rectify_left, rectify_right;
  MatchResult match;
  std::size_t dropped = 0;
  // Position in each MatchedFrame's `others` of each stream (-1: not matched).
  int right_at = -1, depth_at = -1, segmentation_at = -1;
  std::vector<int> joints_at;
  std::vector<TopicUse> uses;
  std::vector<std::string> joint_names;

  io::IoError error(const Stream& s, std::size_t k, const std::string& why) const {
    char stamp[32];
    std::snprintf(stamp, sizeof stamp, "%.6f", s.stamps_s.at(k));
    return io::IoError(file, "topic " + s.topic + ", message at stamp " + stamp + ": " + why);
  }

  DecodedImage image(const Stream& s, std::size_t k) const {
    try {
      return bag->image(s.topic, k);
    } catch (const std::exception& e) {
      throw error(s, k, e.what());
    }
  }

  void check_size(const DecodedImage& d, const Stream& s, std::size_t k) const {
    if (static_cast<std::uint32_t>(d.mat.cols) != camera.width ||
        static_cast<std::uint32_t>(d.mat.rows) != camera.height)
      throw error(s, k,
                  "image is " + std::to_string(d.mat.cols) + "x" + std::to_string(d.mat.rows) +
                      ", the camera " + std::to_string(camera.width) + "x" +
                      std::to_string(camera.height));
  }

  io::ImageF colour(const Stream& s, std::size_t k, const std::optional<Rectifier>& r) const {
    const auto d = image(s, k);
    check_size(d, s, k);
    try {
      auto rgb = to_rgb(d);
      return r ? r->apply(rgb) : rgb;
    } catch (const std::exception& e) {
      throw error(s, k, e.what());
    }
  }
};

namespace {

std::string joined(const std::set<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out.empty() ? "none" : out;
}

}  // namespace

bool is_bag_file(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  char head[13] = {};
  in.read(head, sizeof head);
  return in.gcount() == sizeof head && std::memcmp(head, "#ROSBAG V2.0\n", sizeof head) == 0;
}

BagRecording::BagRecording(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
BagRecording::BagRecording(BagRecording&&) noexcept = default;
BagRecording& BagRecording::operator=(BagRecording&&) noexcept = default;
BagRecording::~BagRecording() = default;

BagRecording BagRecording::open(const fs::path& file, const RecordingOptions& options) {
  auto r = std::make_unique<Impl>();
  r->file = file;
  r->options = options;
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw io::IoError(file, "no such bag file");
  if (!(options.tolerance_s > 0)) throw io::IoError(file, "the time tolerance must be positive");
  if (options.rectify != "auto" && options.rectify != "on" && options.rectify != "off")
    throw io::IoError(file, "rectify must be auto, on or off, not '" + options.rectify + "'");
  try {
    r->bag.emplace(file.string());
  } catch (const std::exception& e) {
    throw io::IoError(file, std::string("not a readable ROS bag: ") + e.what());
  }
  try {
    // Topic -> type, as the bag's connections say.
    const auto types = r->bag->topics();
    std::set<std::string> names;
    for (const auto& [topic, type] : types) names.insert(topic);
    const auto given = [&](const std::string& t) {
      return std::find(options.topics.given.begin(), options.topics.given.end(), t) !=
             options.topics.given.end();
    };
    // Resolves a role's topic (or its image_transport sibling NAME/compressed, for depth
    // NAME/compressedDepth) and checks its type; an absent optional topic leaves the stream
    // unused.
    const auto resolve = [&](Stream& s, const std::string& role, const std::string& name,
                             bool required, std::vector<std::string> allowed,
                             const char* sibling = "/compressed") {
      s.role = role;
      if (name.empty()) return;
      std::string topic = name;
      if (!types.count(topic) && types.count(name + sibling)) topic = name + sibling;
      if (!types.count(topic)) {
        if (required || given(name))
          throw io::IoError(
              file, "has no " + role + " topic " + name + " (its topics: " + joined(names) + ")");
        return;
      }
      const auto& type = types.at(topic);
      if (std::find(allowed.begin(), allowed.end(), type) == allowed.end()) {
        std::string want;
        for (const auto& a : allowed) want += (want.empty() ? "" : " or ") + a;
        throw io::IoError(file, role + " topic " + topic + " is " + type + ", expected " + want);
      }
      s.topic = topic;
      s.type = type;
    };
    const auto& t = options.topics;
    resolve(r->left, "left image", t.left, true, {kImage, kCompressed});
    resolve(r->right, "right image", t.right, false, {kImage, kCompressed});
    resolve(r->depth, "depth", t.depth, false, {kImage, kCompressed}, "/compressedDepth");
    resolve(r->segmentation, "segmentation", t.segmentation, false, {kImage, kCompressed});
    for (const auto& j : t.joints) {
      Stream s;
      resolve(s, "joint state", j, false, {kJointState});
      if (s.used()) r->joints.push_back(std::move(s));
    }
    Stream left_info, right_info;
    resolve(left_info, "camera info", t.left_info, false, {kCameraInfo});
    resolve(right_info, "right camera info", t.right_info, false, {kCameraInfo});

    // Stamps: the header's (the record time when a driver leaves it zero).
    const auto index = [&](Stream& s) {
      if (!s.used()) return;
      for (const auto& m : r->bag->stamps(s.topic)) s.stamps_s.push_back(m.stamp_s);
    };
    for (Stream* s : {&r->left, &r->right, &r->depth, &r->segmentation}) index(*s);
    for (auto& s : r->joints) index(s);
    if (r->left.stamps_s.empty())
      throw io::IoError(file, "the left image topic " + r->left.topic + " has no messages");

    // The camera: --camera, else the camera infos.
    const auto first_info = [&](const Stream& s) -> std::optional<CameraInfoData> {
      if (!s.used()) return std::nullopt;
      return r->bag->first_camera_info(s.topic);
    };
    if (options.camera) {
      r->camera = *options.camera;
      if (options.rectify == "on")
        throw io::IoError(file,
                          "cannot rectify with a camera file (the camera infos have D, R, P)");
    } else {
      const auto li = first_info(left_info);
      if (!li)
        throw io::IoError(file, "has no camera info on " + t.left_info +
                                    " (name its topic with --camera-info-topic, or give a camera "
                                    "file with --camera)");
      const auto ri = r->right.used() ? first_info(right_info) : std::nullopt;
      try {
        r->camera = camera_from_info(*li, ri ? &*ri : nullptr);
      } catch (const std::exception& e) {
        throw io::IoError(
            file, "camera info " + std::string(ri ? "(left, right)" : "") + ": " + e.what());
      }
      if (ri) r->disparity_offset = rosio::disparity_offset_px(*li, *ri);
      const bool rect = options.rectify == "on" ||
                        (options.rectify == "auto" &&
                         (needs_rectification(*li) || (ri && needs_rectification(*ri))));
      if (rect) {
        r->rectify_left.emplace(*li);
        if (ri) r->rectify_right.emplace(*ri);
      }
    }
    r->camera.depth_scale_m = options.depth_scale_m;

    // Match: right, depth and segmentation are required per frame when used, joints optional.
    std::vector<StampStream> others;
    const auto add = [&](const Stream& s, bool required) {
      if (!s.used()) return -1;
      others.push_back({s.topic, required, s.stamps_s});
      return static_cast<int>(others.size() - 1);
    };
    r->right_at = add(r->right, true);
    r->depth_at = add(r->depth, true);
    r->segmentation_at = add(r->segmentation, true);
    for (const auto& s : r->joints) r->joints_at.push_back(add(s, false));
    r->match = match_frames(r->left.stamps_s, others, options.tolerance_s);
    for (const auto& rep : r->match.reports) r->dropped += rep.dropped;
    // A frame dropped for several streams is one frame.
    std::set<std::int64_t> dropped_ids;
    for (const auto& rep : r->match.reports)
      if (rep.dropped) dropped_ids.insert(rep.id);
    r->dropped = dropped_ids.size();
    if (r->match.frames.empty())
      throw io::IoError(file, "no frame has every stream within " +
                                  std::to_string(options.tolerance_s) + " s of its left image (" +
                                  std::to_string(r->left.stamps_s.size()) + " left images)");

    for (const Stream* s : {&r->left, &r->right, &r->depth, &r->segmentation})
      if (s->used()) r->uses.push_back({s->role, s->topic, s->type, s->stamps_s.size()});
    for (const auto& s : r->joints) {
      r->uses.push_back({s.role, s.topic, s.type, s.stamps_s.size()});
      // Joint names from the first message of each topic.
      if (!s.stamps_s.empty())
        for (const auto& n : r->bag->joints(s.topic, 0).names)
          if (std::find(r->joint_names.begin(), r->joint_names.end(), n) == r->joint_names.end())
            r->joint_names.push_back(n);
    }
    if (!options.camera) r->uses.push_back({"camera info", left_info.topic, kCameraInfo, 0});
  } catch (const io::IoError&) {
    throw;
  } catch (const std::exception& e) {
    throw io::IoError(file, std::string("not a readable ROS bag: ") + e.what());
  }
  return BagRecording(std::move(r));
}

const fs::path& BagRecording::file() const {
  return impl_->file;
}
const io::CameraInfo& BagRecording::camera() const {
  return impl_->camera;
}
const io::ClassTable& BagRecording::classes() const {
  return impl_->options.classes;
}
std::size_t BagRecording::frame_count() const {
  return impl_->match.frames.size();
}
std::int64_t BagRecording::frame_id(std::size_t i) const {
  return impl_->match.frames.at(i).id;
}
double BagRecording::stamp_s(std::size_t i) const {
  return impl_->match.frames.at(i).stamp_s;
}
std::size_t BagRecording::left_messages() const {
  return impl_->left.stamps_s.size();
}
const std::vector<MatchReport>& BagRecording::reports() const {
  return impl_->match.reports;
}
std::size_t BagRecording::dropped_frames() const {
  return impl_->dropped;
}
bool BagRecording::has_right() const {
  return impl_->right.used();
}
bool BagRecording::has_depth() const {
  return impl_->depth.used();
}
bool BagRecording::has_segmentation() const {
  return impl_->segmentation.used();
}
bool BagRecording::has_joints() const {
  return !impl_->joints.empty();
}
bool BagRecording::rectified() const {
  return impl_->rectify_left.has_value();
}
double BagRecording::disparity_offset_px() const {
  return impl_->disparity_offset;
}
const std::vector<TopicUse>& BagRecording::topics() const {
  return impl_->uses;
}
std::vector<std::string> BagRecording::joint_names() const {
  return impl_->joint_names;
}

io::Frame BagRecording::load(std::size_t index) const {
  const auto& r = *impl_;
  const auto& m = r.match.frames.at(index);
  io::Frame f;
  f.id = m.id;
  f.index = index;
  f.rgb = r.colour(r.left, m.reference, r.rectify_left);
  try {
    if (r.right_at >= 0) f.right = r.colour(r.right, *m.others[r.right_at], r.rectify_right);
    if (r.depth_at >= 0) {
      const auto k = *m.others[r.depth_at];
      const auto d = r.image(r.depth, k);
      r.check_size(d, r.depth, k);
      try {
        f.depth_m = to_depth_m(d, r.options.depth_scale_m);
      } catch (const std::exception& e) {
        throw r.error(r.depth, k, e.what());
      }
    }
    if (r.segmentation_at >= 0) {
      const auto k = *m.others[r.segmentation_at];
      const auto d = r.image(r.segmentation, k);
      r.check_size(d, r.segmentation, k);
      try {
        to_semantics(d, static_cast<std::uint32_t>(r.options.classes.size()), f);
      } catch (const std::exception& e) {
        throw r.error(r.segmentation, k, e.what());
      }
    }
  } catch (const io::IoError&) {
    throw;
  } catch (const std::exception& e) {
    throw io::IoError(r.file, e.what());
  }
  return f;
}

std::map<std::string, double> BagRecording::joints(std::size_t index) const {
  const auto& r = *impl_;
  const auto& m = r.match.frames.at(index);
  std::map<std::string, double> out;
  for (std::size_t j = 0; j < r.joints.size(); ++j) {
    const auto at = m.others[static_cast<std::size_t>(r.joints_at[j])];
    if (!at) continue;
    const auto& s = r.joints[j];
    try {
      for (const auto& [k, v] : joint_positions(r.bag->joints(s.topic, *at))) out[k] = v;
    } catch (const std::exception& e) {
      throw r.error(s, *at, e.what());
    }
  }
  return out;
}

}  // namespace semsuper::rosio
