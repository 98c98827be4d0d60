// Command-line parsing for the semsuper subcommands (by CLI11): --name VALUE, --name=VALUE,
// flags, positionals, generated --help text. Unknown options are errors.
#pragma once
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "semsuper/io/error.h"

namespace semsuper::cli {

/// Wrong use of the command line: printed with a hint to --help, exit code 2 (the libraries'
/// semsuper::UsageError).
using UsageError = ::semsuper::UsageError;

/// Exit codes shared by every subcommand.
/// kInterrupted: SIGINT / SIGTERM, after the outputs of the frames done were written (128 + 2,
/// as shells report a process stopped by SIGINT).
enum ExitCode : int { kOk = 0, kFailure = 1, kUsage = 2, kNoDevice = 3, kInterrupted = 130 };

struct Option {
  std::string name;        ///< without the leading dashes
  std::string value_name;  ///< empty for a flag
  std::string help;
  std::string default_value;  ///< shown in --help; empty: none
  /// The heading --help lists it under ("input", "method", ...); groups in the order they first
  /// appear. Empty: under "options".
  std::string group = {};
};

/// `options` with their group set to `group` (for CommandSpec lists built from parts).
std::vector<Option> in_group(std::vector<Option> options, const std::string& group);

struct CommandSpec {
  std::string name;
  std::string summary;
  std::string usage;        ///< e.g. "semsuper demo [options]"
  std::string description;  ///< longer text for --help
  std::vector<Option> options;
  std::size_t max_positionals = 0;
  /// ROS 1 remapping arguments (`from:=to`, `__name:=`, `__ns:=`, `_param:=value`, ...: every
  /// argument holding ":=", roscpp's rule) are taken out before parsing, for ros::init.
  bool ros_arguments = false;
};

class Args {
 public:
  /// Parses argv after the subcommand. --help is always accepted.
  Args(const CommandSpec& spec, const std::vector<std::string>& argv);

  bool help() const { return help_; }
  bool flag(const std::string& name) const;
  std::optional<std::string> get(const std::string& name) const;
  std::string get_or(const std::string& name, const std::string& fallback) const;
  /// Typed access: throws UsageError naming the option when the value does not parse.
  double get_double(const std::string& name, double fallback) const;
  long long get_int(const std::string& name, long long fallback) const;
  const std::vector<std::string>& positionals() const { return positionals_; }
  /// The ROS remapping arguments, in their order (CommandSpec::ros_arguments; else empty).
  const std::vector<std::string>& ros_arguments() const { return ros_arguments_; }
  /// Every option given, by name (flags: "1"; --set: the lists joined by ',').
  const std::map<std::string, std::string>& values() const { return values_; }

 private:
  const CommandSpec& spec_;
  std::map<std::string, std::string> values_;
  std::vector<std::string> positionals_;
  std::vector<std::string> ros_arguments_;
  bool help_ = false;
};

std::string help_text(const CommandSpec& spec);

/// Options every GPU command takes.
std::vector<Option> device_options();

}  // namespace semsuper::cli
