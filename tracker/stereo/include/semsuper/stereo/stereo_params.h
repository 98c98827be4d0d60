// The stereo matcher's parameters as tables (io/param_table.h): the options of `semsuper depth`,
// `track` and `check` (--num-disparities, ...), the ROS node's private parameters
// (~stereo/num_disparities, ...) and their help lines are generated from them.
#pragma once
#include "semsuper/io/param_table.h"
#include "semsuper/stereo/stereo.h"

namespace semsuper::stereo {

/// The SgbmParams that are options, by key "stereo.FIELD" (a field's name) and option name. Each
/// entry checks its own range; SgbmParams::validate checks the fields together.
const io::param::Table<SgbmParams>& sgbm_param_table();
/// stereo.images (--images auto|raw|rectified): whether the images still need rectifying. Not a
/// ROS parameter: the node rectifies by its camera infos.
const io::param::Table<ImageState>& image_state_table();

}  // namespace semsuper::stereo
