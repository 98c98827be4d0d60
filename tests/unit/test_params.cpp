// The tracker's parameter table: every preset survives a round trip through its JSON form, and
// bad keys or values are errors that name them.
#include <catch2/catch.hpp>

#include <charconv>

#include "semsuper/io/json.h"
#include "semsuper/tracker/params.h"

using namespace semsuper;

namespace {
void apply(tracker::TrackerParams& p, const io::JsonValue& v, const std::string& prefix) {
  for (const auto& [k, child] : v.as_object()) {
    const std::string key = prefix.empty() ? k : prefix + "." + k;
    if (key == "method") continue;
    if (child.is_object()) {
      apply(p, child, key);
    } else if (child.is_bool()) {
      tracker::set_param(p, key, child.as_bool() ? "true" : "false");
    } else if (child.is_number()) {
      char buf[64];
      const auto r = std::to_chars(buf, buf + sizeof buf, child.as_number());
      tracker::set_param(p, key, std::string(buf, r.ptr));
    } else {
      tracker::set_param(p, key, child.as_string());
    }
  }
}
}  // namespace

TEST_CASE("params: every preset round-trips through params_json", "[params]") {
  for (const auto& method : tracker::method_names()) {
    INFO(method);
    const auto preset = tracker::method_preset(method);
    const std::string text = tracker::params_json(preset, method);
    const auto json = io::parse_json(text, "params.json");
    CHECK(json.at("method").as_string() == method);
    tracker::TrackerParams back;  // defaults, then the file
    apply(back, json, "");
    CHECK(tracker::params_json(back, method) == text);
    for (const auto& e : tracker::param_entries())
      CHECK(tracker::get_param(back, e.key) == tracker::get_param(preset, e.key));
  }
  // The presets differ where the paper's methods differ.
  CHECK(tracker::get_param(tracker::method_preset("super"), "semantic.icp") == "none");
  CHECK(tracker::get_param(tracker::method_preset("semantic-super"), "semantic.icp") == "jsd");
  CHECK(tracker::param_entries().size() > 40);
}

TEST_CASE("params: set_param parses and rejects with the key named", "[params]") {
  tracker::TrackerParams p;
  tracker::set_param(p, "solver.arap_weight", "2.5");
  CHECK(p.solver.arap_weight == 2.5);
  tracker::set_param(p, "fusion.unseen_frames_before_delete", "12");
  CHECK(p.fusion.unseen_frames_before_delete == 12u);
  tracker::set_param(p, "fuse", "off");
  CHECK_FALSE(p.fuse);
  tracker::set_param(p, "semantic.icp", "same_label");
  CHECK(p.semantic.icp == tracker::SemanticIcp::same_label);
  tracker::set_param(p, "min_depth_m", "0.02");
  CHECK(tracker::get_param(p, "min_depth_m") == "0.02");  // a float prints as written

  CHECK_THROWS_WITH(tracker::set_param(p, "solver.arap_wieght", "1"),
                    Catch::Contains("unknown parameter 'solver.arap_wieght'") &&
                        Catch::Contains("solver.arap_weight"));
  CHECK_THROWS_WITH(tracker::set_param(p, "solver.max_iterations", "2.5"),
                    Catch::Contains("solver.max_iterations") && Catch::Contains("integer"));
  CHECK_THROWS_WITH(tracker::set_param(p, "solver.arap_weight", "ten"),
                    Catch::Contains("not a number"));
  CHECK_THROWS_WITH(tracker::set_param(p, "fuse", "maybe"), Catch::Contains("not a boolean"));
  CHECK_THROWS_WITH(tracker::set_param(p, "semantic.icp", "jsdd"),
                    Catch::Contains("none, jsd or same_label"));
}
