// The dataset options of every command that opens a dataset folder, generated from io's table
// (dataset_params.h).
#include "cli.h"
#include "param_options.h"
#include "semsuper/io/dataset_params.h"

namespace semsuper::tools {

std::vector<cli::Option> dataset_options() {
  return options_of(io::dataset_param_table());
}

io::DatasetOptions dataset_options_from(const cli::Args& args) {
  io::DatasetOptions o;
  apply_options(io::dataset_param_table(), args, o);
  if (!(o.monodepth_min_depth > 0 && o.monodepth_max_depth > o.monodepth_min_depth &&
        o.monodepth_unit_m > 0))
    throw cli::UsageError(
        "Monodepth2 depth needs 0 < --monodepth-min < --monodepth-max and --monodepth-unit-m > 0");
  return o;
}

}  // namespace semsuper::tools
