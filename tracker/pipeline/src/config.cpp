#include "semsuper/pipeline/config.h"

#include <charconv>
#include <map>
#include <string>
#include <vector>

#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"
#include "semsuper/io/json.h"
#include "semsuper/io/yaml.h"

namespace semsuper::pipeline {

namespace {

namespace fs = std::filesystem;

// A key given twice (in one mapping, spelt nested and dotted, or again in a `set` list) is an
// error: a file's value must not depend on which of the two a reader keeps (nlohmann and
// yaml-cpp keep both; the parameters took the last, `method` the first).
class KeyLines {
 public:
  explicit KeyLines(const fs::path& file) : file_(file) {}
  void add(const std::string& key, int line) {
    const auto [it, fresh] = lines_.emplace(key, line);
    if (fresh) return;
    throw io::IoError(
        file_,
        (line ? "line " + std::to_string(line) + ": " : std::string()) + key + " is given twice" +
            (it->second ? " (first on line " + std::to_string(it->second) + ")" : std::string()) +
            "; a configuration gives each key once");
  }
  const std::map<std::string, int>& lines() const { return lines_; }

 private:
  fs::path file_;
  std::map<std::string, int> lines_;
};

// JSON's keys with their lines, from the text (already parsed, so well formed): the dotted path
// of every object key outside lists, and the keys of the top-level "set" list's texts. A key
// given twice is an error; returns each key's line (so errors name it, as YAML's do).
std::map<std::string, int> check_json_keys(const fs::path& file, const std::string& text) {
  KeyLines keys(file);
  struct Level {
    bool object = false, expect_key = false, counted = false;
    std::string path;
  };
  std::vector<Level> stack;
  std::string last;  // the dotted path of the last key read
  int line = 1;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
    } else if (c == '"') {
      const int at = line;
      std::string str;
      for (++i; i < text.size() && text[i] != '"'; ++i) {
        if (text[i] == '\\' && i + 1 < text.size()) str += text[i++];
        str += text[i];
      }
      if (stack.empty() || !stack.back().counted) continue;
      Level& top = stack.back();
      if (top.object && top.expect_key) {
        last = top.path.empty() ? str : top.path + "." + str;
        keys.add(last, at);
        top.expect_key = false;
      } else if (!top.object && top.path == "set") {
        const auto eq = str.find('=');
        if (eq != std::string::npos && eq > 0) keys.add(str.substr(0, eq), at);
      }
    } else if (c == '{' || c == '[') {
      const bool in_object = !stack.empty() && stack.back().object;
      const bool counted = stack.empty() || (in_object && stack.back().counted);
      stack.push_back({c == '{', c == '{', counted, in_object ? last : std::string()});
    } else if ((c == '}' || c == ']') && !stack.empty()) {
      stack.pop_back();
    } else if (c == ',' && !stack.empty() && stack.back().object) {
      stack.back().expect_key = true;
    }
  }
  return keys.lines();
}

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
// top-level `set` may list KEY=VALUE texts. Each entry keeps the line of its key. `keys` (null
// under a merge, whose keys the mapping's own may override) finds keys given twice.
void flatten_yaml(const fs::path& file, const YAML::Node& node, const std::string& prefix, int line,
                  std::vector<ConfigEntry>& out, KeyLines* keys) {
  const std::string where = line ? "line " + std::to_string(line) + ": " : io::yaml_line(node);
  if (node.IsMap()) {
    for (const auto& kv : node) {
      if (!kv.first.IsScalar() || kv.first.Scalar().empty())
        throw io::IoError(file, io::yaml_line(kv.first) + "keys must be names");
      const std::string& key = kv.first.Scalar();
      const int key_line = kv.first.Mark().line + 1;
      if (key == "<<") {
        flatten_yaml(file, kv.second, prefix, key_line, out, nullptr);
      } else {
        const std::string dotted = prefix.empty() ? key : prefix + "." + key;
        if (keys) keys->add(dotted, key_line);
        flatten_yaml(file, kv.second, dotted, key_line, out, keys);
      }
    }
    return;
  }
  if (prefix.empty()) throw io::IoError(file, where + "must hold a YAML mapping of parameters");
  if (node.IsSequence() && prefix == "set") {
    for (const auto& item : node) {
      if (!item.IsScalar())
        throw io::IoError(file, io::yaml_line(item) + "set: KEY=VALUE expected");
      add_set_item(file, io::yaml_line(item), item.Scalar(), item.Mark().line + 1, out);
      if (keys) keys->add(out.back().key, out.back().line);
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
    const std::string text = io::read_file(file);
    const io::JsonValue root = io::parse_json(text, file);
    const auto lines = check_json_keys(file, text);
    flatten(file, root, "", out);
    for (auto& e : out)  // the line of each key (a set item's: of its KEY)
      if (const auto it = lines.find(e.key); it != lines.end() && e.line == 0) e.line = it->second;
    return out;
  }
  if (ext == ".yaml" || ext == ".yml") {
    std::vector<ConfigEntry> out;
    const YAML::Node root = io::read_yaml(file);
    // yaml-cpp's Load reads the first document only: a second one is not silently dropped.
    try {
      std::string text = io::read_file(file);
      if (text.rfind("%YAML:", 0) == 0) text.replace(0, text.find('\n'), "#");  // as read_yaml
      const auto documents = YAML::LoadAll(text);
      if (documents.size() > 1 && !documents[1].IsNull())
        throw io::IoError(file, io::yaml_line(documents[1]) +
                                    "a second YAML document; a configuration file holds one "
                                    "mapping of parameters");
    } catch (const YAML::Exception&) {  // read_yaml reported what it could read
    }
    if (!root.IsMap()) throw io::IoError(file, "must hold a YAML mapping of parameters");
    KeyLines keys(file);
    flatten_yaml(file, root, "", 0, out, &keys);
    return out;
  }
  throw io::IoError(file, "configuration files are .json, .yaml or .yml");
}

}  // namespace semsuper::pipeline
