// The parameter tables of the tool half, the stereo matcher and the dataset (io/param_table.h):
// every entry is a command-line option and, where the node reads the table, a ROS parameter;
// a value given either way reaches the struct, and a bad one is refused naming the parameter.
#include <catch2/catch.hpp>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "cli.h"
#include "node_params.h"
#include "semsuper/io/dataset_params.h"
#include "semsuper/stereo/stereo_params.h"
#include "semsuper/tool/tool_params.h"
#include "stereo_options.h"
#include "tool_tracking.h"

namespace semsuper::tools {
std::vector<cli::Option> dataset_options();
io::DatasetOptions dataset_options_from(const cli::Args& args);
}  // namespace semsuper::tools

using namespace semsuper;
using semsuper::cli::Args;
using semsuper::cli::CommandSpec;
using semsuper::cli::Option;

namespace {

// Per key: a valid value other than the default, the text get() gives for it, and a value the
// entry refuses (empty: free text, none).
struct Sample {
  std::string value, expect, bad;
};
const std::map<std::string, Sample>& samples() {
  static const std::map<std::string, Sample> s = {
      {"tool.particles", {"50", "50", "0"}},
      {"tool.seed", {"7", "7", "-1"}},
      {"tool.use_depth", {"off", "false", "maybe"}},
      {"tool.bias_joints", {"roll,wrist", "roll,wrist", "roll,,wrist"}},
      {"tool.mask", {"both", "both", "outline"}},
      {"tool.mask_dilate_px", {"2.5", "2.5", "101"}},
      {"stereo.images", {"raw", "raw", "warped"}},
      {"stereo.num_disparities", {"64", "64", "8"}},
      {"stereo.min_disparity", {"-16", "-16", "1.5"}},
      {"stereo.block_size", {"7", "7", "40"}},
      {"stereo.p1", {"100", "100", "-1"}},
      {"stereo.p2", {"400", "400", "x"}},
      {"stereo.uniqueness_ratio", {"15", "15", "101"}},
      {"stereo.speckle_window", {"50", "50", "-5"}},
      {"stereo.speckle_range", {"4", "4", "-1"}},
      {"stereo.mode", {"sgbm", "sgbm", "4way"}},
      {"stereo.lr_check", {"off", "false", "2"}},
      {"stereo.lr_max_diff_px", {"2", "2", "-0.5"}},
      {"stereo.fill_holes_px", {"3", "3", "-3"}},
      {"stereo.min_depth_m", {"0.01", "0.01", "-1"}},
      {"stereo.max_depth_m", {"0.5", "0.5", "nan"}},
      {"dataset.layout", {"native", "native", "flat"}},
      {"dataset.camera_file", {"cam.json", "cam.json", ""}},
      {"dataset.intrinsics_preset", {"super-v2", "super-v2", ""}},
      {"dataset.seg_model", {"deeplab", "deeplab", ""}},
      {"dataset.monodepth_min_depth", {"0.2", "0.2", "-0.2"}},
      {"dataset.monodepth_max_depth", {"50", "50", "fifty"}},
      {"dataset.monodepth_unit_m", {"0.1", "0.1", "-1"}},
  };
  return s;
}

// `options` parsed from argv as a command's are.
struct Parsed {
  CommandSpec spec;
  Args args;
  Parsed(std::vector<Option> options, const std::vector<std::string>& argv)
      : spec{"test", "", "", "", std::move(options), 0}, args(spec, argv) {}
};

bool has_option(const std::vector<Option>& options, const std::string& name) {
  for (const auto& o : options)
    if (o.name == name) return true;
  return false;
}

std::string usage_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const UsageError& e) {
    return e.what();
  }
  return "(no error)";
}

// For every entry of `table`: its option is among `options`; --OPTION VALUE through `from`
// gives the struct the value; a bad value is a UsageError naming the option and the key.
template <class S, class From>
void check_options(const io::param::Table<S>& table, const std::vector<Option>& options,
                   From from) {
  REQUIRE(!table.entries.empty());
  for (const auto& e : table.entries) {
    INFO(e.key);
    REQUIRE(samples().count(e.key));
    const auto& sample = samples().at(e.key);
    REQUIRE(!e.option.empty());
    CHECK(has_option(options, e.option));
    CHECK(table.owns(e.key));
    CHECK(sample.expect != e.get(S{}));  // the sample is not the default: it shows
    Parsed given(options, {"--" + e.option, sample.value});
    CHECK(e.get(from(given.args)) == sample.expect);
    if (sample.bad.empty()) continue;
    Parsed bad(options, {"--" + e.option, sample.bad});
    const auto what = usage_error([&] { from(bad.args); });
    INFO(what);
    CHECK(what.find("--" + e.option) != std::string::npos);
    // A value a single entry can refuse names its key; SgbmParams::validate's cross checks name
    // the field.
    const auto field = e.key.substr(e.key.find('.') + 1);
    CHECK(what.find(field) != std::string::npos);
  }
}

// For every entry of a table the ROS node reads: ~KEY reaches the struct, a bad value is refused
// naming ~KEY.
template <class S, class Field>
void check_ros(const io::param::Table<S>& table, Field field) {
  for (const auto& e : table.entries) {
    INFO(e.key);
    const auto& sample = samples().at(e.key);
    tracker::TrackerParams tracker;
    tool::ToolFilterParams tool;
    stereo::SgbmParams sgbm;
    tools::apply_node_parameters({{e.key, sample.value}}, tracker, tool, sgbm);
    CHECK(e.get(field(tool, sgbm)) == sample.expect);
    if (sample.bad.empty()) continue;
    const auto what = usage_error([&] {
      tracker::TrackerParams t2;
      tool::ToolFilterParams tool2;
      stereo::SgbmParams sgbm2;
      tools::apply_node_parameters({{e.key, sample.bad}}, t2, tool2, sgbm2);
    });
    INFO(what);
    const auto field_name = e.key.substr(e.key.find('.') + 1);
    CHECK((what.find("ROS parameter ~" + e.key) != std::string::npos ||
           (what.find("ROS parameters: ") != std::string::npos &&
            what.find(field_name) != std::string::npos)));
  }
}

}  // namespace

TEST_CASE("param tables: every tool, stereo and dataset entry is an option that sets its field",
          "[params]") {
  check_options(tool::tool_filter_table(), tools::tool_options(),
                [](const Args& a) { return tools::tool_params_from(a); });
  check_options(tool::tool_mask_table(), tools::tool_mask_options(),
                [](const Args& a) { return tools::tool_mask_from(a); });
  check_options(stereo::sgbm_param_table(), tools::stereo_options(),
                [](const Args& a) { return tools::sgbm_params_from(a); });
  check_options(stereo::image_state_table(), tools::stereo_options(),
                [](const Args& a) { return tools::image_state_from(a); });
  check_options(io::dataset_param_table(), tools::dataset_options(),
                [](const Args& a) { return tools::dataset_options_from(a); });
  // Every sample belongs to an entry (no stale rows).
  std::size_t entries =
      tool::tool_filter_table().entries.size() + tool::tool_mask_table().entries.size() +
      stereo::sgbm_param_table().entries.size() + stereo::image_state_table().entries.size() +
      io::dataset_param_table().entries.size();
  CHECK(entries == samples().size());
}

TEST_CASE("param tables: the options keep the names and defaults they had by hand", "[params]") {
  const auto find = [](const std::vector<Option>& options, const std::string& name) {
    for (const auto& o : options)
      if (o.name == name) return o;
    FAIL("no option --" << name);
    return Option{};
  };
  const auto stereo = tools::stereo_options();
  CHECK(stereo.front().name == "calibration");  // hand-written: a path
  CHECK(find(stereo, "num-disparities").default_value == "128");
  CHECK(find(stereo, "p1").default_value == "8 x 3 x block^2");
  CHECK(find(stereo, "sgbm-mode").value_name == "3way|sgbm|hh");
  CHECK(find(stereo, "sgbm-mode").default_value == "3way");
  CHECK(find(stereo, "lr-check").value_name == "on|off");
  CHECK(find(stereo, "lr-check").default_value == "on");
  CHECK(find(stereo, "lr-max-diff").default_value == "1");
  CHECK(find(stereo, "images").value_name == "auto|raw|rectified");
  CHECK(find(stereo, "max-depth").default_value == "0");
  const auto tool = tools::tool_options();
  CHECK(find(tool, "tool-particles").default_value == "300");
  CHECK(find(tool, "tool-depth").default_value == "on");
  CHECK(find(tool, "tool-biases").default_value == "none");
  CHECK(find(tools::tool_mask_options(), "tool-mask-dilate").default_value == "4");
  CHECK(find(tools::tool_mask_options(), "tool-mask").value_name ==
        "auto|segmentation|silhouette|both");
  const auto dataset = tools::dataset_options();
  CHECK(find(dataset, "layout").value_name == "auto|native|python-super");
  CHECK(find(dataset, "camera").default_value.empty());
  CHECK(find(dataset, "seg-model").default_value == "the only one");
  CHECK(find(dataset, "monodepth-unit-m").default_value == "0.05");
}

TEST_CASE("param tables: the ROS node's ~tool/ and ~stereo/ parameters set their fields",
          "[params]") {
  check_ros(tool::tool_filter_table(),
            [](const tool::ToolFilterParams& t, const stereo::SgbmParams&) { return t; });
  check_ros(stereo::sgbm_param_table(),
            [](const tool::ToolFilterParams&, const stereo::SgbmParams& s) { return s; });
  // The tracker's keys still go to the tracker; keys of tables the node does not read are refused
  // by name.
  tracker::TrackerParams tracker;
  tool::ToolFilterParams tool;
  stereo::SgbmParams sgbm;
  tools::apply_node_parameters({{"solver.arap_weight", "5"}, {"stereo.block_size", "7"}}, tracker,
                               tool, sgbm);
  CHECK(tracker.solver.arap_weight == 5.0);
  CHECK(sgbm.block_size == 7);
  for (const char* key : {"tool.mask", "stereo.images", "dataset.layout", "tool.particle"}) {
    INFO(key);
    const auto what = usage_error([&] {
      tracker::TrackerParams t;
      tools::apply_node_parameters({{key, "1"}}, t, tool, sgbm);
    });
    CHECK(what.find(std::string("ROS parameter ~") + key) != std::string::npos);
    CHECK(what.find("unknown parameter") != std::string::npos);
  }
  // Cross checks after all parameters: p2 must exceed p1.
  const auto what = usage_error([&] {
    stereo::SgbmParams s;
    tools::apply_node_parameters({{"stereo.p1", "400"}, {"stereo.p2", "100"}}, tracker, tool, s);
  });
  CHECK(what.find("ROS parameters: stereo: need 0 < p1 < p2") != std::string::npos);
}

TEST_CASE("param tables: io's parsing, shared with the tracker's table", "[params]") {
  namespace p = io::param;
  CHECK(p::parse_number("k", "0.25") == 0.25);
  CHECK_THROWS_WITH(p::parse_number("k", "1e400"), "k: '1e400' is not a number");
  CHECK_THROWS_WITH(p::parse_integer("k", "-3"), "k: '-3' is not a non-negative integer");
  CHECK(p::parse_signed("k", "-3") == -3);
  CHECK_THROWS_WITH(p::parse_signed("k", "2.5"), "k: '2.5' is not an integer");
  CHECK(p::parse_bool("k", "on"));
  CHECK_FALSE(p::parse_bool("k", "false"));
  CHECK_THROWS_WITH(p::check_range("k", "9", 9, {0, 5, "px"}), "k: '9' is not in 0..5 px");
  CHECK_THROWS_WITH(p::check_range("k", "-1", -1, {0}), "k: '-1' is not >= 0");
  CHECK_THROWS_WITH(p::check_range("k", "0", 0, {1, 1000000}), "k: '0' is not in 1..1000000");
  CHECK(p::number_text(0.1f) == "0.1");
  // The tracker's table answers with the same words.
  tracker::TrackerParams t;
  CHECK_THROWS_WITH(tracker::set_param(t, "solver.arap_weight", "x"),
                    "solver.arap_weight: 'x' is not a number");
  CHECK_THROWS_WITH(tracker::set_param(t, "solver.optimiser", "sgd"),
                    "solver.optimiser: 'sgd' is not lm, adam or gauss-newton");
  CHECK_THROWS_WITH(tracker::set_param(t, "border_px", "-1"),
                    "border_px: '-1' is not a non-negative integer");
  CHECK_THROWS_WITH(tracker::set_param(t, "flow.finest_scale", "0.5"),
                    "flow.finest_scale: '0.5' is not an integer");
  tracker::set_param(t, "flow.finest_scale", "-1");
  CHECK(tracker::get_param(t, "flow.finest_scale") == "-1");
}
