// The tracker's parameter table: every preset survives a round trip through its JSON form, and
// bad keys or values are errors that name them.
#include <catch2/catch.hpp>

#include <algorithm>
#include <charconv>
#include <string>
#include <vector>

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

TEST_CASE("params: every option alias sets its parameter; its help default is the parameter's",
          "[params]") {
  // The option names the scripts and users know (README, tests/scripts): none may disappear.
  const std::vector<std::string> known = {"iterations",
                                          "max-correspondences",
                                          "arap",
                                          "face",
                                          "rot",
                                          "optimiser",
                                          "edge-mm",
                                          "bilateral-px",
                                          "jsd-scale",
                                          "soft-skinning",
                                          "same-label-fusion",
                                          "morph-soft-labels",
                                          "morph-edge-offset",
                                          "morph-max-offset",
                                          "morph-dead-zone",
                                          "morph-max-behind-mm"};
  const auto& aliases = tracker::param_aliases();
  for (const auto& name : known) {
    INFO(name);
    CHECK(std::count_if(aliases.begin(), aliases.end(),
                        [&](const tracker::ParamAlias& a) { return a.option == name; }) == 1);
  }
  for (const auto& method : tracker::method_names()) {
    const auto preset = tracker::method_preset(method);
    for (const auto& a : aliases) {
      INFO(method << " --" << a.option << " -> " << a.key);
      const std::string param = tracker::get_param(preset, a.key);  // throws for unknown keys
      const std::string shown = tracker::alias_value(a, preset);
      if (param == "true" || param == "false") {
        CHECK(shown == (param == "true" ? "on" : "off"));
      } else if (a.scale == 1.0) {
        CHECK(shown == param);
      } else {
        CHECK(std::stod(shown) == Approx(std::stod(param) * a.scale).epsilon(1e-7));
      }
      // The help default, given as the option, leaves the parameter as it was.
      auto p = preset;
      tracker::set_alias(p, a, shown);
      CHECK(tracker::get_param(p, a.key) == param);
    }
  }
  auto p = tracker::method_preset("super");
  const auto edge = *std::find_if(aliases.begin(), aliases.end(), [](const tracker::ParamAlias& a) {
    return a.option == "edge-mm";
  });
  tracker::set_alias(p, edge, "7.5");
  CHECK(p.graph.target_edge_length_m == Approx(0.0075));
  CHECK_THROWS_WITH(tracker::set_alias(p, edge, "7mm"), Catch::Contains("--edge-mm: '7mm'"));
}

TEST_CASE("params: Gauss-Newton steps by the terms unless set", "[params]") {
  // solver.gn_iterations 0 (the default) runs four steps with the flow term, which begins each
  // frame from its warm start near the motion, and five without (the paper's rows, from
  // identity); a number set is what runs, whatever the terms.
  auto with_flow = tracker::method_preset("semantic-super");
  REQUIRE(with_flow.flow.weight > 0);
  CHECK(with_flow.solver.gn_iterations == 0);
  CHECK(with_flow.validate().empty());
  CHECK(tracker::gauss_newton_steps(with_flow) == 4);
  auto paper = with_flow;
  paper.flow.weight = 0;
  CHECK(tracker::gauss_newton_steps(paper) == 5);
  CHECK(tracker::gauss_newton_steps(tracker::method_preset("super")) == 5);
  tracker::set_param(with_flow, "solver.gn_iterations", "7");
  CHECK(tracker::gauss_newton_steps(with_flow) == 7);
  tracker::set_param(paper, "solver.gn_iterations", "2");
  CHECK(tracker::gauss_newton_steps(paper) == 2);
  tracker::set_param(paper, "solver.gn_iterations", "1001");
  CHECK_FALSE(paper.validate().empty());
}
