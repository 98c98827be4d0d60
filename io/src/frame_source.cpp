#include "semsuper/io/frame_source.h"

#include <limits>
#include <stdexcept>

#include "semsuper/io/error.h"

namespace semsuper::io {

FrameSource dataset_source(const Dataset& d) {
  FrameSource s;
  s.camera = d.camera();
  s.classes = d.classes();
  s.count = d.frame_count();
  s.load = [&d](std::size_t i) { return d.load(i); };
  s.frame_id = [&d](std::size_t i) { return d.frame_id(i); };
  if (d.tracks_file()) s.ground_truth = d.read_ground_truth();
  return s;
}

void select_frames(FrameSource& source, const std::string& spec) {
  if (source.synth_tracks) throw std::logic_error("select_frames: not for synthetic sources");
  const auto number = [&](const std::string& text) {
    std::size_t used = 0;
    long long v = 0;
    try {
      v = std::stoll(text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (text.empty() || used != text.size())
      throw UsageError("--frames takes N (the first N frames) or A:B (frame ids A to B), not '" +
                       spec + "'");
    return v;
  };
  std::vector<std::size_t> keep;
  const auto colon = spec.find(':');
  if (colon == std::string::npos) {
    const long long n = number(spec);
    if (n <= 0) throw UsageError("--frames N: N must be at least 1");
    for (std::size_t i = 0; i < source.count && i < static_cast<std::size_t>(n); ++i)
      keep.push_back(i);
  } else {
    const std::string a = spec.substr(0, colon), b = spec.substr(colon + 1);
    const long long lo = a.empty() ? std::numeric_limits<long long>::min() : number(a);
    const long long hi = b.empty() ? std::numeric_limits<long long>::max() : number(b);
    for (std::size_t i = 0; i < source.count; ++i)
      if (source.frame_id(i) >= lo && source.frame_id(i) <= hi) keep.push_back(i);
  }
  if (keep.empty())
    throw UsageError("--frames " + spec + " keeps no frame (the input's frame ids are " +
                     (source.count ? std::to_string(source.frame_id(0)) + " to " +
                                         std::to_string(source.frame_id(source.count - 1))
                                   : std::string("none")) +
                     ")");
  auto index = std::make_shared<std::vector<std::size_t>>(std::move(keep));
  source.count = index->size();
  source.load = [base = source.load, index](std::size_t i) { return base(index->at(i)); };
  source.frame_id = [base = source.frame_id, index](std::size_t i) { return base(index->at(i)); };
}

}  // namespace semsuper::io
