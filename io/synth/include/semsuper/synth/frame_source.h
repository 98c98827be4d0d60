// A synthetic preset as a frame source: rendered in memory, frame by frame (no files).
#pragma once
#include <cstdint>
#include <string>

#include "semsuper/io/frame_source.h"

namespace semsuper::synth {

/// A synthetic preset rendered in memory (no files); seed 0: the preset's.
io::FrameSource synth_source(const std::string& preset, bool noisy, std::uint32_t frames,
                             std::uint32_t width = 0, std::uint32_t height = 0,
                             std::uint32_t seed = 0);

}  // namespace semsuper::synth
