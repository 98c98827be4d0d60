// How a dataset folder is read (DatasetOptions) as a table (param_table.h): the options of every
// command that opens a dataset (--layout, --camera, --intrinsics, --seg-model, --monodepth-*)
// and their help lines are generated from it.
#pragma once
#include "semsuper/io/dataset.h"
#include "semsuper/io/param_table.h"

namespace semsuper::io {

/// The DatasetOptions that are options, by key "dataset.FIELD" (`camera`, given by a caller, is
/// none).
const param::Table<DatasetOptions>& dataset_param_table();

}  // namespace semsuper::io
