// Tracker configuration files: every parameter (tracker::param_entries) from JSON or YAML,
// nested by group ({"solver": {"arap_weight": 5}}, or `solver:` then indented keys) or as
// dotted keys ("solver.arap_weight"); "method" picks the preset the file starts from; "set" may
// list "KEY=VALUE" texts like the --set option. YAML is read by yaml-cpp (comments, quotes, flow
// style, anchors and "<<" merges).
#pragma once
#include <filesystem>
#include <string>
#include <vector>

namespace semsuper::pipeline {

struct ConfigEntry {
  std::string key;    ///< dotted
  std::string value;  ///< as text
  int line = 0;       ///< YAML: the line; JSON: 0
};

/// Reads `file` (.json, .yaml or .yml). Throws io::IoError naming the file (and line) for
/// syntax errors and for lists other than "set" (no parameter is a list).
std::vector<ConfigEntry> read_config(const std::filesystem::path& file);

}  // namespace semsuper::pipeline
