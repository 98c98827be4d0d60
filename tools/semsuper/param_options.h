// Command-line options and ROS parameters generated from a parameter table
// (io/param_table.h): the option list with help and defaults, and the values given applied to the
// struct with the table's parsing and checks.
#pragma once
#include <stdexcept>
#include <string>
#include <vector>

#include "cli.h"
#include "semsuper/io/param_table.h"

namespace semsuper::tools {

/// One option per entry that has one, in the table's order.
template <class S>
std::vector<cli::Option> options_of(const io::param::Table<S>& table) {
  std::vector<cli::Option> out;
  for (const auto& e : table.entries)
    if (!e.option.empty()) out.push_back({e.option, e.value_name, e.help, e.default_value()});
  return out;
}

/// Sets the options given on `s`. Throws cli::UsageError "--OPTION: KEY: reason".
template <class S>
void apply_options(const io::param::Table<S>& table, const cli::Args& args, S& s) {
  for (const auto& e : table.entries) {
    if (e.option.empty()) continue;
    const auto v = args.get(e.option);
    if (!v) continue;
    try {
      e.set(s, *v);
    } catch (const std::invalid_argument& err) {
      throw cli::UsageError("--" + e.option + ": " + err.what());
    }
  }
}

/// Sets the ROS parameter `key` (flattened: "stereo.block_size") on `s` when it is of the
/// table's group; false when it is not. Throws cli::UsageError "ROS parameter ~KEY: ..." for an
/// unknown key of the group or a bad value.
template <class S>
bool apply_ros_parameter(const io::param::Table<S>& table, const std::string& key,
                         const std::string& value, S& s) {
  if (!table.owns(key)) return false;
  try {
    table.set(s, key, value);
  } catch (const std::invalid_argument& err) {
    throw cli::UsageError("ROS parameter ~" + key + ": " + err.what());
  }
  return true;
}

}  // namespace semsuper::tools
