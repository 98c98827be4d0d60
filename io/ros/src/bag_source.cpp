#include "semsuper/rosio/bag_source.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "semsuper/io/error.h"
#include "semsuper/tool/tool_model.h"

namespace semsuper::rosio {

namespace fs = std::filesystem;

io::FrameSource bag_frame_source(std::shared_ptr<const BagRecording> recording) {
  io::FrameSource s;
  s.camera = recording->camera();
  s.classes = recording->classes();
  s.count = recording->frame_count();
  s.frame_id = [recording](std::size_t i) { return recording->frame_id(i); };
  s.load = [recording](std::size_t i) { return recording->load(i); };
  return s;
}

tool::Kinematics bag_kinematics(const BagRecording& r, const fs::path& dir) {
  tool::Kinematics k = tool::read_tool_setup(dir);
  if (!r.has_joints())
    throw io::IoError(r.file(),
                      "--kinematics needs joint states, and the bag has none on the "
                      "joint state topics");
  for (const auto& name : k.readings.joint_names)
    if (std::find(r.joint_names().begin(), r.joint_names().end(), name) == r.joint_names().end())
      throw io::IoError(
          r.file(), "the joint states have no joint '" + name + "' of " + k.model_file.string());
  const auto actuated = k.model.actuated();
  std::size_t non_finite = 0;  // frames whose readings hold a NaN / inf: no tool there
  std::string first;
  for (std::size_t i = 0; i < r.frame_count(); ++i) {
    const auto j = r.joints(i);
    std::vector<double> values;
    for (std::size_t a = 0; a < actuated.size(); ++a) {
      const auto it = j.find(k.readings.joint_names[a]);
      if (it == j.end()) break;
      const auto& joint = k.model.joints[static_cast<std::size_t>(actuated[a])];
      if (!std::isfinite(it->second)) {
        if (!non_finite++)
          first = "frame " + std::to_string(r.frame_id(i)) + ", joint '" + joint.name + "'";
        break;
      }
      if (!(it->second >= joint.lower && it->second <= joint.upper))
        throw io::IoError(r.file(), "frame " + std::to_string(r.frame_id(i)) + ": joint '" +
                                        joint.name + "' reads " + std::to_string(it->second) +
                                        ", outside its limits");
      values.push_back(it->second);
    }
    if (values.size() != actuated.size()) continue;
    k.readings.frame_ids.push_back(r.frame_id(i));
    k.readings.values.push_back(std::move(values));
  }
  // A bad reading skips the tool for its frame only, as a missing one does: the tissue is kept.
  if (non_finite)
    std::fprintf(stderr,
                 "semsuper: %s: %zu frame(s) with a non-finite joint reading (first: %s): the tool "
                 "is not tracked there\n",
                 r.file().c_str(), non_finite, first.c_str());
  return k;
}

io::Tracks bag_ground_truth(const BagRecording& r, const fs::path& file) {
  const auto t = io::read_tracks(file);
  std::set<std::int64_t> ids;
  for (std::size_t i = 0; i < r.frame_count(); ++i) ids.insert(r.frame_id(i));
  io::Tracks out;
  out.point_count = t.point_count;
  out.point_ids = t.point_ids;
  out.boundary_distance_px = t.boundary_distance_px;
  std::size_t gone = 0;
  const auto w = static_cast<double>(r.camera().width), h = static_cast<double>(r.camera().height);
  for (std::size_t f = 0; f < t.frame_ids.size(); ++f) {
    if (!ids.count(t.frame_ids[f])) {
      ++gone;
      continue;
    }
    out.frame_ids.push_back(t.frame_ids[f]);
    for (std::size_t p = 0; p < t.point_count; ++p) {
      const auto& e = t.at(f, p);
      if (e.visible && !(e.x >= 0 && e.y >= 0 && e.x < w && e.y < h))
        throw io::IoError(file, "frame " + std::to_string(t.frame_ids[f]) + ", point " +
                                    std::to_string(p) + " lies outside the image");
      out.entries.push_back(e);
    }
  }
  if (gone)
    std::printf(
        "semsuper: %s: %zu labelled frame(s) are not frames of the bag (dropped or "
        "beyond it), not scored\n",
        file.c_str(), gone);
  if (out.frame_ids.empty())
    throw io::IoError(file, "labels no frame of the bag (frame ids are the left images' ranks)");
  return out;
}

std::vector<std::string> match_report_lines(const BagRecording& r) {
  std::map<std::string, std::vector<std::int64_t>> dropped, partial;
  for (const auto& rep : r.reports())
    (rep.dropped ? dropped : partial)[rep.stream].push_back(rep.id);
  const auto ids = [](const std::vector<std::int64_t>& v) {
    std::string s;
    for (std::size_t k = 0; k < v.size() && k < 20; ++k) s += (k ? "," : "") + std::to_string(v[k]);
    if (v.size() > 20) s += ",... (" + std::to_string(v.size()) + ")";
    return s;
  };
  std::vector<std::string> lines;
  for (const auto& [topic, v] : dropped)
    lines.push_back("  dropped              " + std::to_string(v.size()) + " frame(s) without " +
                    topic + " within the tolerance: " + ids(v));
  for (const auto& [topic, v] : partial)
    lines.push_back("  no joint state       " + std::to_string(v.size()) + " frame(s) without " +
                    topic + " within the tolerance: " + ids(v));
  return lines;
}

}  // namespace semsuper::rosio
