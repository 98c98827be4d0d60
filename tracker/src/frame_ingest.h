// The frame's per-pixel conversions for the device (Tracker's ingest), out of tracker.cpp: one
// pass per output, written where the kernels read them (the buffers' mapped memory where the
// host can write it in place) and branch-free in the pixel loop, so that the ~13 MB a 640x480
// frame puts on the device is written once (issue #40: the host share of a frame).
#pragma once
#include <glm/vec4.hpp>

#include <cstdint>
#include <span>
#include <vector>

#include "semsuper/engine/buffer.h"
#include "semsuper/tracker/tracker.h"

namespace semsuper::tracker {

/// Writes a buffer's contents with `write(span)`: in place where the host can write its memory,
/// else into a host copy that is then uploaded.
template <class T, class Write>
void write_buffer(engine::TypedBuffer<T>& buffer, Write&& write) {
  if (const std::span<T> view = buffer.host_write_view(); !view.empty()) return write(view);
  std::vector<T> host(buffer.count());
  write(std::span<T>(host));
  buffer.upload(host);
}

/// Where a buffer's contents are written to be read back on the host as well: its memory where
/// the host writes and reads it in place, else `host` (sized for it; upload_written uploads it).
template <class T>
std::span<T> written_in_place_or(engine::TypedBuffer<T>& buffer, std::vector<T>& host) {
  const std::span<T> view = buffer.host_write_view();
  if (!view.empty() && !buffer.host_view().empty()) return view;
  host.resize(buffer.count());
  return host;
}
/// Uploads what written_in_place_or gave unless it is the buffer's own memory.
template <class T>
void upload_written(engine::TypedBuffer<T>& buffer, std::span<const T> written) {
  if (written.data() != buffer.host_view().data()) buffer.upload(written);
}

/// RGB (3 floats a pixel) -> RGBA vec4s with alpha 1.
void write_colours(std::span<const float> rgb, std::span<glm::vec4> out);
/// The exclusion map as the kernels read it: 0 / the mask's value, as uint32 (empty: all 0).
void write_excluded(std::span<const std::uint8_t> excluded, std::span<std::uint32_t> out);
/// The caller's pixels or those whose label is an excluded class (1 / 0), into `out`.
void exclude_by_class(std::span<const std::uint8_t> excluded, std::span<const std::uint8_t> labels,
                      const std::vector<bool>& excluded_classes, std::vector<std::uint8_t>& out);
/// A frame's per-pixel scores, `groups` vec4s a pixel (its probabilities, or its labels one-hot;
/// classes beyond class_count 0), and labels (the given ones, else the first class with the
/// highest score, as argmax_class). Throws where a label is >= class_count (before writing
/// anything).
void write_semantics(const FrameInput& in, std::uint32_t class_count, std::uint32_t groups,
                     std::span<glm::vec4> scores, std::span<std::uint32_t> labels);

}  // namespace semsuper::tracker
