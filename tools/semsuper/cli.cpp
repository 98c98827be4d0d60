#include "cli.h"

#include <algorithm>
#include <sstream>

namespace semsuper::cli {

namespace {
const Option* find(const CommandSpec& spec, const std::string& name) {
  for (const auto& o : spec.options)
    if (o.name == name) return &o;
  return nullptr;
}
}  // namespace

Args::Args(const CommandSpec& spec, const std::vector<std::string>& argv) : spec_(spec) {
  for (std::size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a == "--help" || a == "-h") {
      help_ = true;
      continue;
    }
    if (a.rfind("--", 0) == 0 && a.size() > 2) {
      std::string name = a.substr(2);
      std::optional<std::string> inline_value;
      if (const auto eq = name.find('='); eq != std::string::npos) {
        inline_value = name.substr(eq + 1);
        name = name.substr(0, eq);
      }
      const Option* o = find(spec, name);
      if (!o) throw UsageError("unknown option --" + name + " for '" + spec.name + "'");
      if (o->value_name.empty()) {
        if (inline_value) throw UsageError("option --" + name + " takes no value");
        values_[name] = "1";
        continue;
      }
      if (!inline_value && i + 1 >= argv.size())
        throw UsageError("option --" + name + " needs a value (" + o->value_name + ")");
      const std::string value = inline_value ? *inline_value : argv[++i];
      // --set KEY=V lists add up when repeated; any other option: the last value counts.
      auto [it, fresh] = values_.try_emplace(name, value);
      if (!fresh) it->second = name == "set" ? it->second + "," + value : value;
      continue;
    }
    if (positionals_.size() >= spec.max_positionals)
      throw UsageError("unexpected argument '" + a + "' for '" + spec.name + "'");
    positionals_.push_back(a);
  }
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

std::string help_text(const CommandSpec& spec) {
  std::ostringstream s;
  s << "usage: " << spec.usage << "\n\n" << spec.summary << "\n";
  if (!spec.description.empty()) s << "\n" << spec.description << "\n";
  std::size_t width = 4;
  if (!spec.options.empty()) {
    s << "\noptions:\n";
    for (const auto& o : spec.options)
      width = std::max(width, o.name.size() + (o.value_name.empty() ? 0 : o.value_name.size() + 1));
    for (const auto& o : spec.options) {
      std::string left = "--" + o.name + (o.value_name.empty() ? "" : " " + o.value_name);
      s << "  " << left << std::string(width + 4 - left.size() + 2, ' ') << o.help;
      if (!o.default_value.empty()) s << " (default: " << o.default_value << ")";
      s << "\n";
    }
  }
  s << "  --help" << std::string(width, ' ') << "show this help\n";
  return s.str();
}

std::vector<Option> device_options() {
  return {
      {"device", "NAME|INDEX", "Vulkan device by index or part of its name; also $SEMSUPER_DEVICE",
       "lavapipe if present"},
      {"validation", "", "enable Vulkan validation layers; also SEMSUPER_VALIDATION=1", ""},
  };
}

}  // namespace semsuper::cli
