#include "semsuper/pipeline/params.h"

#include <stdexcept>

#include "semsuper/pipeline/config.h"

namespace semsuper::pipeline {

void ParamBuild::checked(Step step) {
  const bool now = p.validate().empty();
  if (valid && !now) culprit = std::move(step);
  valid = now;
}

void ParamBuild::finish() const {
  if (const auto problem = p.validate(); !problem.empty()) {
    const std::string where = culprit ? culprit->where + ": " : std::string();
    if (culprit && !culprit->file.empty()) throw ParamFileError(culprit->file, where + problem);
    throw UsageError(where + problem);
  }
}

std::string method_of(const ParamSources& sources) {
  if (sources.method) return *sources.method;
  if (sources.config)
    for (const auto& e : read_config(*sources.config))
      if (e.key == "method") return e.value;
  return kDefaultMethod;
}

void apply_sets(ParamBuild& b, const std::vector<std::string>& sets, const std::string& name) {
  for (const auto& kv : sets) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) throw UsageError(name + ": '" + kv + "' is not KEY=VALUE");
    if (eq == 0) throw UsageError(name + ": '" + kv + "' has no key before '='");
    try {
      tracker::set_param(b.p, kv.substr(0, eq), kv.substr(eq + 1));
    } catch (const std::invalid_argument& err) {
      throw UsageError(name + ": " + err.what());
    }
    b.checked({"", name + " " + kv});
  }
}

ParamBuild build_params(const ParamSources& sources) {
  ParamBuild b;
  const auto& file = sources.config;
  const auto entries = file ? read_config(*file) : std::vector<ConfigEntry>{};
  const auto line_of = [](const ConfigEntry& e) {
    return e.line ? "line " + std::to_string(e.line) + ": " : std::string();
  };
  // The method comes from the sources, else the file: an unknown one is blamed where it was
  // given.
  const ConfigEntry* file_method = nullptr;
  for (const auto& e : entries)
    if (e.key == "method") file_method = &e;
  try {
    b.p = tracker::method_preset(method_of(sources));
  } catch (const std::invalid_argument& e) {
    if (!sources.method && file_method)
      throw ParamFileError(*file, line_of(*file_method) + "method: " + e.what());
    throw UsageError(sources.method_name + ": " + e.what());
  }
  b.valid = b.p.validate().empty();
  for (const auto& e : entries) {
    if (e.key == "method") continue;
    try {
      tracker::set_param(b.p, e.key, e.value);
    } catch (const std::invalid_argument& err) {
      throw ParamFileError(*file, line_of(e) + err.what());
    }
    b.checked({file->string(), line_of(e) + e.key + " = " + e.value});
  }
  apply_sets(b, sources.sets, sources.set_name);
  return b;
}

tracker::TrackerParams tracker_params(const ParamSources& sources) {
  const auto b = build_params(sources);
  b.finish();
  return b.p;
}

}  // namespace semsuper::pipeline
