// The stereo tables (stereo_params.h). Option names, value names, help and defaults are those the
// hand-written options had; the defaults come from SgbmParams.
#include "semsuper/stereo/stereo_params.h"

namespace semsuper::stereo {

namespace p = io::param;

const p::Table<SgbmParams>& sgbm_param_table() {
  using S = SgbmParams;
  const p::Range non_negative{0};
  static const p::Table<SgbmParams> t{
      "stereo",
      {
          p::with_option(p::number("stereo.num_disparities", &S::num_disparities,
                                   "SGBM search range in px, a multiple of 16", {16, 4096, "px"}),
                         "num-disparities", "N"),
          p::with_option(
              p::number("stereo.min_disparity", &S::min_disparity, "SGBM smallest disparity"),
              "min-disparity", "D"),
          p::with_option(
              p::number("stereo.block_size", &S::block_size, "SGBM matching block, odd", {1, 31}),
              "block-size", "N"),
          p::with_option(p::number("stereo.p1", &S::p1,
                                   "SGBM smoothness penalty for +-1 px changes", non_negative),
                         "p1", "P", "8 x 3 x block^2"),
          p::with_option(
              p::number("stereo.p2", &S::p2, "SGBM penalty for larger changes", non_negative), "p2",
              "P", "32 x 3 x block^2"),
          p::with_option(p::number("stereo.uniqueness_ratio", &S::uniqueness_ratio,
                                   "SGBM uniqueness margin in percent", {0, 100, "%"}),
                         "uniqueness", "PCT"),
          p::with_option(p::number("stereo.speckle_window", &S::speckle_window,
                                   "remove disparity islands smaller than this (0 off)",
                                   {0, p::Range{}.hi, "px"}),
                         "speckle-window", "PX"),
          p::with_option(
              p::number("stereo.speckle_range", &S::speckle_range,
                        "disparity change allowed within an island", {0, p::Range{}.hi, "px"}),
              "speckle-range", "PX"),
          p::with_option(
              p::choice<S, std::string>("stereo.mode", &S::mode,
                                        {{"3way", "3way"}, {"sgbm", "sgbm"}, {"hh", "hh"}},
                                        "SGBM paths: the fast 3-way, 5, or 8 (much more memory)"),
              "sgbm-mode"),
          p::with_option(p::boolean("stereo.lr_check", &S::lr_check,
                                    "left-right consistency check (matches both ways)"),
                         "lr-check"),
          p::with_option(
              p::number("stereo.lr_max_diff_px", &S::lr_max_diff_px,
                        "largest left-right disagreement kept", {0, p::Range{}.hi, "px"}),
              "lr-max-diff", "PX"),
          p::with_option(p::number("stereo.fill_holes_px", &S::fill_holes_px,
                                   "fill row gaps up to PX wide with the farther side (0 off)",
                                   {0, p::Range{}.hi, "px"}),
                         "fill-holes", "PX"),
          p::with_option(p::number("stereo.min_depth_m", &S::min_depth_m,
                                   "depth below this is invalid", {0, p::Range{}.hi, "m"}),
                         "min-depth", "M"),
          p::with_option(
              p::number("stereo.max_depth_m", &S::max_depth_m,
                        "depth above this is invalid (0 = no limit)", {0, p::Range{}.hi, "m"}),
              "max-depth", "M"),
      }};
  return t;
}

const p::Table<ImageState>& image_state_table() {
  static const p::Table<ImageState> t{
      "stereo",
      {p::with_option(p::choice_entry<ImageState, ImageState>(
                          "stereo.images", [](auto& s) -> auto& { return s; },
                          {{"auto", ImageState::automatic},
                           {"raw", ImageState::raw},
                           {"rectified", ImageState::rectified}},
                          "whether the images still need rectifying"),
                      "images")}};
  return t;
}

}  // namespace semsuper::stereo
