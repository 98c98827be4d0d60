#include "cli.h"

#include <algorithm>
#include <cctype>
#include <sstream>

#include <CLI/CLI.hpp>

namespace semsuper::cli {

namespace {
const Option* find(const CommandSpec& spec, const std::string& name) {
  for (const auto& o : spec.options)
    if (o.name == name) return &o;
  return nullptr;
}
}  // namespace

// CLI11 parses; the messages stay one line each, naming the option.
Args::Args(const CommandSpec& spec, const std::vector<std::string>& argv) : spec_(spec) {
  CLI::App app(spec.summary, spec.name);
  app.set_help_flag();  // --help is answered by help_text
  app.allow_extras();   // unknown options and surplus arguments: reported below, by name
  app.add_flag("-h,--help", help_);
  std::map<std::string, CLI::Option*> options;
  for (const auto& o : spec.options) {
    if (o.value_name.empty()) {
      // --flag=VALUE is refused (CLI11 would take --strict=false as --strict).
      options[o.name] = app.add_flag("--" + o.name)
                            ->disable_flag_override()
                            ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    } else {
      // Every occurrence is kept: --set lists add up, any other option's last value counts.
      options[o.name] = app.add_option("--" + o.name)
                            ->type_size(1)
                            ->expected(1)
                            ->allow_extra_args(false)
                            ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
    }
  }
  std::vector<std::string> positionals;
  app.add_option("positionals", positionals)->expected(0, CLI::detail::expected_max_vector_size);
  // ROS remappings never reach CLI11 (an option's value might take one, or it a positional).
  std::vector<std::string> rest;
  for (const auto& a : argv) {
    if (spec.ros_arguments && a.find(":=") != std::string::npos)
      ros_arguments_.push_back(a);
    else
      rest.push_back(a);
  }
  std::vector<std::string> reversed(rest.rbegin(), rest.rend());  // CLI11 consumes from the back
  try {
    app.parse(reversed);
  } catch (const CLI::ArgumentMismatch& e) {
    // The option the message names: "--NAME" not followed by more of a name, or NAME first.
    const std::string what = e.what();
    const auto names = [&](const std::string& name) {
      if (what.rfind(name + " ", 0) == 0) return true;  // "strict was given a ... override"
      const std::string flag = "--" + name;
      for (auto at = what.find(flag); at != std::string::npos; at = what.find(flag, at + 1)) {
        const std::size_t end = at + flag.size();
        if (end == what.size() || !(std::isalnum(static_cast<unsigned char>(what[end])) ||
                                    what[end] == '-' || what[end] == '_'))
          return true;
      }
      return false;
    };
    for (const auto& [name, opt] : options) {
      if (!names(name)) continue;
      const auto& value_name = find(spec, name)->value_name;
      if (value_name.empty()) throw UsageError("option --" + name + " takes no value");
      throw UsageError("option --" + name + " needs a value (" + value_name + ")");
    }
    throw UsageError(what);
  } catch (const CLI::ParseError& e) {
    throw UsageError(e.what());
  }
  for (const auto& extra : app.remaining()) {
    if (extra.rfind("--", 0) == 0 && extra.size() > 2) {
      const std::string name = extra.substr(2, extra.find('=') - 2);
      if (find(spec, name)) throw UsageError("option --" + name + " takes no value");
      throw UsageError("unknown option --" + name + " for '" + spec.name + "'");
    }
    if (extra.rfind("-", 0) == 0 && extra.size() > 1 && !std::isdigit(extra[1]))
      throw UsageError("unknown option " + extra + " for '" + spec.name + "'");
    throw UsageError("unexpected argument '" + extra + "' for '" + spec.name + "'");
  }
  if (positionals.size() > spec.max_positionals)
    throw UsageError("unexpected argument '" + positionals[spec.max_positionals] + "' for '" +
                     spec.name + "'");
  for (const auto& [name, opt] : options) {
    if (opt->count() == 0) continue;
    if (find(spec, name)->value_name.empty()) {
      values_[name] = "1";
      continue;
    }
    const auto& given = opt->results();
    std::string joined;
    for (const auto& v : given) joined += (joined.empty() ? "" : ",") + v;
    values_[name] = name == "set" ? joined : given.back();
  }
  positionals_ = std::move(positionals);
}

bool Args::flag(const std::string& name) const {
  return values_.count(name) > 0;
}

std::optional<std::string> Args::get(const std::string& name) const {
  const auto it = values_.find(name);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

std::string Args::get_or(const std::string& name, const std::string& fallback) const {
  return get(name).value_or(fallback);
}

double Args::get_double(const std::string& name, double fallback) const {
  const auto v = get(name);
  if (!v) return fallback;
  try {
    std::size_t used = 0;
    const double d = std::stod(*v, &used);
    if (used != v->size()) throw std::invalid_argument("trailing characters");
    return d;
  } catch (const std::exception&) {
    throw UsageError("option --" + name + ": '" + *v + "' is not a number");
  }
}

long long Args::get_int(const std::string& name, long long fallback) const {
  const auto v = get(name);
  if (!v) return fallback;
  try {
    std::size_t used = 0;
    const long long n = std::stoll(*v, &used);
    if (used != v->size()) throw std::invalid_argument("trailing characters");
    return n;
  } catch (const std::exception&) {
    throw UsageError("option --" + name + ": '" + *v + "' is not an integer");
  }
}

std::vector<Option> in_group(std::vector<Option> options, const std::string& group) {
  for (auto& o : options) o.group = group;
  return options;
}

std::string help_text(const CommandSpec& spec) {
  std::ostringstream s;
  s << "usage: " << spec.usage << "\n\n" << spec.summary << "\n";
  if (!spec.description.empty()) s << "\n" << spec.description << "\n";
  std::size_t width = 4;
  for (const auto& o : spec.options)
    width = std::max(width, o.name.size() + (o.value_name.empty() ? 0 : o.value_name.size() + 1));
  // Grouped by heading, the groups in the order they first appear; ungrouped ones as "options".
  std::vector<std::string> groups;
  for (const auto& o : spec.options) {
    const std::string g = o.group.empty() ? "options" : o.group;
    if (std::find(groups.begin(), groups.end(), g) == groups.end()) groups.push_back(g);
  }
  for (const auto& g : groups) {
    s << "\n" << g << ":\n";
    for (const auto& o : spec.options) {
      if ((o.group.empty() ? "options" : o.group) != g) continue;
      std::string left = "--" + o.name + (o.value_name.empty() ? "" : " " + o.value_name);
      s << "  " << left << std::string(width + 4 - left.size() + 2, ' ') << o.help;
      if (!o.default_value.empty()) s << " (default: " << o.default_value << ")";
      s << "\n";
    }
  }
  if (groups.empty()) s << "\noptions:\n";
  s << "  --help" << std::string(width, ' ') << "show this help\n";
  return s.str();
}

std::vector<Option> device_options() {
  return {
      {"device", "NAME|INDEX", "Vulkan device by index or part of its name; also $SEMSUPER_DEVICE",
       "a discrete GPU, then an integrated one, then lavapipe"},
      {"validation", "", "enable Vulkan validation layers; also SEMSUPER_VALIDATION=1", ""},
  };
}

}  // namespace semsuper::cli
