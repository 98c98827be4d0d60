// Where tracker parameters come from, in order: the method's preset, a configuration file (JSON
// or YAML, config.h), then KEY=VALUE texts; each step checked so that an invalid result names
// the step that made it so.
#pragma once
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "semsuper/io/error.h"
#include "semsuper/tracker/params.h"

namespace semsuper::pipeline {

/// A bad parameter name or value in a configuration file (an io::IoError naming the file and
/// line), as opposed to a file that cannot be read.
class ParamFileError : public io::IoError {
 public:
  using io::IoError::IoError;
};

/// Where tracker parameters come from, in order: the method's preset (`method`, else the
/// file's "method", else semantic-super), the configuration file, then `sets` ("KEY=VALUE").
/// `method_name` and `set_name` name them in messages ("--method" and "--set" for the command
/// line).
struct ParamSources {
  std::optional<std::string> method;
  std::optional<std::filesystem::path> config;
  std::vector<std::string> sets;
  std::string method_name = "--method", set_name = "--set";
};
/// The parameters of `sources`, validated. Throws UsageError for a bad method or set
/// (named by method_name / set_name), ParamFileError for a bad key or value in the file,
/// io::IoError for a file that cannot be read; each names the parameter.
tracker::TrackerParams tracker_params(const ParamSources& sources);
/// The method `sources` give (as method_from does for the command line).
std::string method_of(const ParamSources& sources);

/// The default method: what a run without options tracks with.
inline constexpr const char* kDefaultMethod = "semantic-super";

/// Parameters being built step by step. Value checks span parameters (TrackerParams::validate),
/// so each step is checked after it is applied: when the end result is invalid, the step that
/// made it so is named (file, line, key; or the option).
struct ParamBuild {
  struct Step {
    std::string file;   ///< empty: the command line
    std::string where;  ///< "line 3: solver.arap_weight = -5", "--set solver.arap_weight=-5"
  };
  tracker::TrackerParams p;
  std::optional<Step> culprit;
  bool valid = true;

  /// After a step was applied: remembers it when it made valid parameters invalid.
  void checked(Step step);
  /// Throws for the first step that made the parameters invalid (ParamFileError for a file's,
  /// UsageError for the command line's).
  void finish() const;
};
/// "KEY=VALUE" items (named `name` in messages: "--set"), each checked as it is applied.
void apply_sets(ParamBuild& build, const std::vector<std::string>& sets, const std::string& name);
/// The preset, then the configuration file, then the sets (not yet finished).
ParamBuild build_params(const ParamSources& sources);

}  // namespace semsuper::pipeline
