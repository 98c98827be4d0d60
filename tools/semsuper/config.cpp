#include "config.h"

#include <charconv>
#include <sstream>

#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"
#include "semsuper/io/json.h"

namespace semsuper::tools {

namespace {

namespace fs = std::filesystem;

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

void flatten(const fs::path& file, const io::JsonValue& v, const std::string& prefix,
             std::vector<ConfigEntry>& out) {
  if (v.is_object()) {
    for (const auto& [k, child] : v.as_object())
      flatten(file, child, prefix.empty() ? k : prefix + "." + k, out);
    return;
  }
  if (prefix.empty()) throw io::IoError(file, "must hold a JSON object");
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

// The YAML subset configuration needs: mappings by indentation, scalars, comments.
std::vector<ConfigEntry> read_yaml(const fs::path& file) {
  std::istringstream in(io::read_file(file));
  std::vector<ConfigEntry> out;
  std::vector<std::pair<std::size_t, std::string>> stack;  // (indent, dotted prefix)
  std::string raw;
  int line_no = 0;
  while (std::getline(in, raw)) {
    ++line_no;
    auto where = [&](const std::string& why) {
      return io::IoError(file, "line " + std::to_string(line_no) + ": " + why);
    };
    std::string line = raw;
    // A '#' starts a comment unless it is inside quotes.
    bool quoted = false;
    for (std::size_t i = 0; i < line.size(); ++i) {
      if (line[i] == '"' || line[i] == '\'') quoted = !quoted;
      if (line[i] == '#' && !quoted && (i == 0 || line[i - 1] == ' ' || line[i - 1] == '\t')) {
        line = line.substr(0, i);
        break;
      }
    }
    if (trim(line).empty() || trim(line) == "---" || trim(line).rfind("%YAML", 0) == 0) continue;
    if (line.find('\t') < line.find_first_not_of(" \t"))
      throw where("indent with spaces, not tabs");
    const std::size_t indent = line.find_first_not_of(' ');
    const std::string body = trim(line);
    if (body.rfind("- ", 0) == 0 || body == "-") throw where("lists are not supported here");
    const auto colon = body.find(':');
    if (colon == std::string::npos) throw where("expected 'key: value'");
    const std::string key = trim(body.substr(0, colon));
    std::string value = trim(body.substr(colon + 1));
    if (key.empty()) throw where("empty key");
    while (!stack.empty() && stack.back().first >= indent) stack.pop_back();
    const std::string full = stack.empty() ? key : stack.back().second + "." + key;
    if (value.empty()) {  // a mapping follows
      stack.emplace_back(indent, full);
      continue;
    }
    if (value.front() == '[' || value.front() == '{')
      throw where("'" + full + "': flow lists and maps are not supported here");
    if (value.size() >= 2 && (value.front() == '"' || value.front() == '\'') &&
        value.back() == value.front())
      value = value.substr(1, value.size() - 2);
    out.push_back({full, value, line_no});
  }
  return out;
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
  if (ext == ".yaml" || ext == ".yml") return read_yaml(file);
  throw io::IoError(file, "configuration files are .json, .yaml or .yml");
}

}  // namespace semsuper::tools
