#include "config.h"

#include <charconv>

#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"
#include "semsuper/io/json.h"
#include "semsuper/io/yaml.h"

namespace semsuper::tools {

namespace {

namespace fs = std::filesystem;

// A `set` list holds KEY=VALUE texts, like the --set option.
void add_set_item(const fs::path& file, const std::string& where, const std::string& item, int line,
                  std::vector<ConfigEntry>& out) {
  const auto eq = item.find('=');
  if (eq == std::string::npos || eq == 0)
    throw io::IoError(file, where + "set: '" + item + "' is not KEY=VALUE");
  out.push_back({item.substr(0, eq), item.substr(eq + 1), line});
}

void flatten(const fs::path& file, const io::JsonValue& v, const std::string& prefix,
             std::vector<ConfigEntry>& out) {
  if (v.is_object()) {
    for (const auto& [k, child] : v.as_object())
      flatten(file, child, prefix.empty() ? k : prefix + "." + k, out);
    return;
  }
  if (prefix.empty()) throw io::IoError(file, "must hold a JSON object");
  if (prefix == "set" && v.is_array()) {
    for (const auto& item : v.as_array()) {
      if (!item.is_string()) throw io::IoError(file, "'set' must list \"KEY=VALUE\" strings");
      add_set_item(file, "", item.as_string(), 0, out);
    }
    return;
  }
  if (v.is_array() || v.is_null())
    throw io::IoError(file, "'" + prefix + "' is " + v.type_name() +
                                "; parameters are numbers, "
                                "booleans or names");
  std::string text;
  if (v.is_bool()) {
    text = v.as_bool() ? "true" : "false";
  } else if (v.is_number()) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, v.as_number());
    text.assign(buf, r.ptr);
  } else {
    text = v.as_string();
  }
  out.push_back({prefix, text, 0});
}

// YAML: nested mappings give dotted keys; "<<" merges a mapping (anchors) into its parent; the
// top-level `set` may list KEY=VALUE texts. Each entry keeps the line of its key.
void flatten_yaml(const fs::path& file, const YAML::Node& node, const std::string& prefix, int line,
                  std::vector<ConfigEntry>& out) {
  const std::string where = line ? "line " + std::to_string(line) + ": " : io::yaml_line(node);
  if (node.IsMap()) {
    for (const auto& kv : node) {
      if (!kv.first.IsScalar() || kv.first.Scalar().empty())
        throw io::IoError(file, io::yaml_line(kv.first) + "keys must be names");
      const std::string& key = kv.first.Scalar();
      const int key_line = kv.first.Mark().line + 1;
      if (key == "<<")
        flatten_yaml(file, kv.second, prefix, key_line, out);
      else
        flatten_yaml(file, kv.second, prefix.empty() ? key : prefix + "." + key, key_line, out);
    }
    return;
  }
  if (prefix.empty()) throw io::IoError(file, where + "must hold a YAML mapping of parameters");
  if (node.IsSequence() && prefix == "set") {
    for (const auto& item : node) {
      if (!item.IsScalar())
        throw io::IoError(file, io::yaml_line(item) + "set: KEY=VALUE expected");
      add_set_item(file, io::yaml_line(item), item.Scalar(), item.Mark().line + 1, out);
    }
    return;
  }
  if (node.IsSequence())
    throw io::IoError(
        file, where + "'" + prefix + "' is a list; parameters are numbers, booleans or names");
  if (!node.IsScalar()) throw io::IoError(file, where + "'" + prefix + "' has no value");
  out.push_back({prefix, node.Scalar(), line});
}

}  // namespace

std::vector<ConfigEntry> read_config(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw io::IoError(file, "no such configuration file");
  const std::string ext = file.extension().string();
  if (ext == ".json") {
    std::vector<ConfigEntry> out;
    flatten(file, io::read_json(file), "", out);
    return out;
  }
  if (ext == ".yaml" || ext == ".yml") {
    std::vector<ConfigEntry> out;
    const YAML::Node root = io::read_yaml(file);
    if (!root.IsMap()) throw io::IoError(file, "must hold a YAML mapping of parameters");
    flatten_yaml(file, root, "", 0, out);
    return out;
  }
  throw io::IoError(file, "configuration files are .json, .yaml or .yml");
}

}  // namespace semsuper::tools
