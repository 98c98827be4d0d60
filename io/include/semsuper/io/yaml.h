// YAML files (parsed by yaml-cpp): camera files and tracker configurations.
#pragma once
#include <filesystem>
#include <string>

#include <yaml-cpp/yaml.h>

namespace semsuper::io {

/// Reads and parses a YAML file. OpenCV's "%YAML:1.0" first line is accepted. Throws IoError
/// naming the file, line and column of a syntax error.
YAML::Node read_yaml(const std::filesystem::path& file);

/// "line N: " for a node read from a file (1-based), or "" when the node has no position.
std::string yaml_line(const YAML::Node& node);

}  // namespace semsuper::io
