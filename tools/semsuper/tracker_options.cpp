#include "tracking.h"

#include <algorithm>
#include <charconv>
#include <sstream>

namespace semsuper::tools {

namespace {

std::string number_text(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}
}  // namespace

std::vector<cli::Option> tracker_options() {
  std::vector<cli::Option> options = {
      {"config", "FILE",
       "tracker parameters from a JSON or YAML file (keys: --help-params; options given here "
       "win)",
       ""},
      {"set", "KEY=V[,KEY=V]",
       "set any tracker parameter (e.g. solver.arap_weight=5); may be repeated", ""},
      {"help-params", "", "list every tracker parameter with its value for --method, and exit", ""},
      {"method", "NAME",
       "super (SuPer: ICP + graph terms), nosoftlabel (hard semantic skinning, same-label ICP, "
       "morph) or semantic-super (soft semantic skinning, JSD-weighted ICP, morph, and beyond "
       "the paper the optical-flow term; --flow off for the paper's)",
       kDefaultMethod},
      // Composite switches: each sets several parameters, or a weight only when turned on.
      {"icp", "on|off", "point-to-plane ICP term (off: the graph terms alone)", "on"},
      {"jsd", "on|off", "weight ICP pairs by exp(-kappa JSD) of their scores (method's)", ""},
      {"morph", "on|off", "semantic morphing loss (method's)", ""},
      {"morph-weight", "W",
       "morphing-loss weight (pixels converted to metres at depth), of a morph term that is on",
       number_text(tracker::kPresetMorphWeight)},
      {"render-loss", "on|off",
       "the render loss: SSIM between the image and the splat-rendered model (paper eq. 5)", "off"},
      {"render-weight", "W", "render-loss weight, with --render-loss on",
       number_text(tracker::kPresetRenderWeight)},
      {"flow", "on|off",
       "optical-flow correspondence term (beyond the paper, like Python-SuPer's latest code): "
       "dense flow from the previous frame moves each surfel's target; flow.* parameters; "
       "--flow off gives the paper's method",
       "method's: on for semantic-super"},
      {"flow-weight", "W", "flow-term weight, of a flow term that is on",
       number_text(tracker::kPresetFlowWeight)},
      {"no-fusion", "", "do not fuse frames into the model", ""}};
  // One option per parameter alias: help and default from the parameter table.
  const auto preset = tracker::method_preset(kDefaultMethod);
  for (const auto& alias : tracker::param_aliases()) {
    std::string help;
    for (const auto& e : tracker::param_entries())
      if (e.key == alias.key) help = e.help;
    help += " (" + alias.key + (alias.unit.empty() ? "" : ", here in " + alias.unit) + ")";
    options.push_back({alias.option, alias.value_name, help, tracker::alias_value(alias, preset)});
  }
  return options;
}

std::string method_from(const cli::Args& args) {
  ParamSources sources;
  sources.method = args.get("method");
  if (const auto file = args.get("config")) sources.config = *file;
  return method_of(sources);
}

namespace {

ParamSources sources_from(const cli::Args& args) {
  ParamSources sources;
  sources.method = args.get("method");
  if (const auto file = args.get("config")) sources.config = *file;
  if (const auto sets = args.get("set")) {
    std::stringstream list(*sets);
    for (std::string kv; std::getline(list, kv, ',');) sources.sets.push_back(kv);
  }
  return sources;
}

}  // namespace

tracker::TrackerParams with_sets(const tracker::TrackerParams& params, const cli::Args& args) {
  ParamBuild b;
  b.p = params;
  b.valid = b.p.validate().empty();
  apply_sets(b, sources_from(args).sets, "--set");
  b.finish();
  return b.p;
}

tracker::TrackerParams tracker_params_from(const cli::Args& args) {
  auto b = build_params(sources_from(args));
  auto& p = b.p;
  const auto before_options = p;
  // Term switches override the preset, so each row of the paper's ablation runs by name.
  auto on_off = [&](const char* name, bool fallback) {
    const auto v = args.get(name);
    if (!v) return fallback;
    if (*v == "on") return true;
    if (*v == "off") return false;
    throw cli::UsageError(std::string("--") + name + " must be on or off, not '" + *v + "'");
  };
  // The parameter aliases (--arap, --edge-mm, ...), then the composite switches.
  for (const auto& alias : tracker::param_aliases()) {
    const auto v = args.get(alias.option);
    if (!v) continue;
    try {
      tracker::set_alias(p, alias, *v);
    } catch (const std::invalid_argument& err) {
      throw cli::UsageError(err.what());
    }
  }
  if (p.bilateral_radius_px < 0 || p.bilateral_radius_px > 8)
    throw cli::UsageError("--bilateral-px must be in 0..8");
  using Icp = tracker::SemanticIcp;
  if (args.get("jsd")) p.semantic.icp = on_off("jsd", false) ? Icp::jsd : Icp::none;
  if (!on_off("icp", true)) p.solver.icp_weight = 0.0;
  // A term switched on without a weight takes the preset weight (or the file's). Each option does
  // one thing: a weight sets the weight of a term that is on (by the method or --NAME on), and
  // is refused for a term that is off or switched off.
  const auto term = [&](const char* name, const char* weight_option, double& weight,
                        double preset_weight) {
    const bool on = on_off(name, weight > 0);
    if (args.get(weight_option) && !on)
      throw cli::UsageError(std::string("--") + weight_option + " sets the weight of the " + name +
                            " term, which is off " +
                            (args.get(name) ? std::string("(--") + name + " off)"
                                            : "in method " + method_from(args)) +
                            ": add --" + name + " on");
    if (!on) {
      weight = 0.0;
      return;
    }
    weight = args.get_double(weight_option, weight > 0 ? weight : preset_weight);
  };
  term("morph", "morph-weight", p.semantic.morph_weight, tracker::kPresetMorphWeight);
  term("render-loss", "render-weight", p.render.weight, tracker::kPresetRenderWeight);
  term("flow", "flow-weight", p.flow.weight, tracker::kPresetFlowWeight);
  if (args.flag("no-fusion")) p.fuse = false;
  // No option may do nothing without a word: --iterations counts LM's iterations only.
  using Optimiser = tracker::SolverParams::Optimiser;
  if (args.get("iterations") && p.solver.optimiser == Optimiser::gauss_newton)
    throw cli::UsageError(
        "--iterations counts Levenberg-Marquardt iterations, and the solver is Gauss-Newton (the "
        "default): use --steps N, or --set solver.optimiser=lm with --iterations");
  if (b.valid && !p.validate().empty()) {  // the named options: name the parameters they changed
    std::string changed;
    for (const auto& e : tracker::param_entries()) {
      const auto v = tracker::get_param(p, e.key);
      if (v != tracker::get_param(before_options, e.key))
        changed += (changed.empty() ? "" : ", ") + e.key + " = " + v;
    }
    b.culprit = ParamBuild::Step{"", changed + " (from the command-line options)"};
  }
  b.finish();
  return p;
}

std::string params_help(const cli::Args& args) {
  const auto p = tracker_params_from(args);
  std::string out = "tracker parameters (value for method " + method_from(args) +
                    " with the options given; set them in --config FILE or with --set KEY=V):\n";
  for (const auto& e : tracker::param_entries()) {
    std::string left = "  " + e.key + " = " + tracker::get_param(p, e.key);
    left.resize(std::max<std::size_t>(left.size() + 1, 50), ' ');
    out += left + e.help + " [" + e.type + "]\n";
  }
  return out;
}

}  // namespace semsuper::tools
