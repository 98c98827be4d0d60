// The dataset table (dataset_params.h). Option names, value names, help and defaults are those
// the hand-written options had; the defaults come from DatasetOptions.
#include "semsuper/io/dataset_params.h"

namespace semsuper::io {

const param::Table<DatasetOptions>& dataset_param_table() {
  using S = DatasetOptions;
  namespace p = param;
  const p::Range positive{0};  // > 0 and min < max: the commands check them together
  static const p::Table<DatasetOptions> t{
      "dataset",
      {
          p::with_option(
              p::choice<S, std::string>(
                  "dataset.layout", &S::layout,
                  {{"auto", "auto"}, {"native", "native"}, {"python-super", "python-super"}},
                  "dataset layout"),
              "layout"),
          p::with_option(p::text("dataset.camera_file", &S::camera_file,
                                 "camera file (JSON/YAML) overriding the dataset's"),
                         "camera", "FILE"),
          p::with_option(p::text("dataset.intrinsics_preset", &S::intrinsics_preset,
                                 "intrinsics preset instead of a camera file (super-v2)"),
                         "intrinsics", "PRESET"),
          p::with_option(p::text("dataset.seg_model", &S::seg_model,
                                 "Python-SuPer: folder under seg/ to read"),
                         "seg-model", "NAME", "the only one"),
          p::with_option(
              p::number("dataset.monodepth_min_depth", &S::monodepth_min_depth,
                        "Python-SuPer depth: Monodepth2 min depth (baseline units)", positive),
              "monodepth-min", "D"),
          p::with_option(
              p::number("dataset.monodepth_max_depth", &S::monodepth_max_depth,
                        "Python-SuPer depth: Monodepth2 max depth (baseline units)", positive),
              "monodepth-max", "D"),
          p::with_option(p::number("dataset.monodepth_unit_m", &S::monodepth_unit_m,
                                   "Python-SuPer depth: metres per baseline unit", positive),
                         "monodepth-unit-m", "M"),
      }};
  return t;
}

}  // namespace semsuper::io
