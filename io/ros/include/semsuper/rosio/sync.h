// Matching the messages of several topics into frames by their header stamps, as a recording or
// a live node receives them: every left image is a frame; each other stream contributes its
// message nearest in time (message_filters' approximate policy reduced to nearest neighbour),
// when it lies within the tolerance. A frame that lacks a required stream is dropped and
// reported; an optional stream (joint states) is simply absent from it.
#pragma once
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace semsuper::rosio {

/// One stream's stamps (seconds), in any order (a bag's record order need not be stamp order).
struct StampStream {
  std::string name;  ///< the topic, for reports
  bool required = true;
  std::vector<double> stamps_s;
};

/// One matched frame: the reference message and, per other stream, the index (into that
/// stream's stamps as given) of its message, or nothing.
struct MatchedFrame {
  std::int64_t id = 0;        ///< the reference message's rank in stamp order (0, 1, ...)
  std::size_t reference = 0;  ///< index into the reference stamps as given
  double stamp_s = 0;
  std::vector<std::optional<std::size_t>> others;  ///< per stream of `others`
};

/// A frame the matching dropped (a required stream had nothing within the tolerance), or an
/// optional stream missing from a kept frame.
struct MatchReport {
  std::int64_t id = 0;
  double stamp_s = 0;
  std::string stream;     ///< the stream that had no message close enough
  double nearest_s = -1;  ///< |stamp difference| of its nearest message (-1: it had none)
  bool dropped = true;    ///< false: an optional stream, the frame was kept
};

struct MatchResult {
  std::vector<MatchedFrame> frames;
  std::vector<MatchReport> reports;
};

/// Matches every reference stamp (frame ids by stamp order) against `others`: nearest message
/// per stream, kept when |difference| <= tolerance_s. Ties go to the earlier message.
MatchResult match_frames(const std::vector<double>& reference_s,
                         const std::vector<StampStream>& others, double tolerance_s);

/// The index (into `sorted`, ascending) of the value nearest `t`; nothing when empty.
std::optional<std::size_t> nearest(const std::vector<double>& sorted, double t);

}  // namespace semsuper::rosio
