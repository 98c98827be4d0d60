#include "semsuper/io/yaml.h"

#include "semsuper/io/error.h"
#include "semsuper/io/json.h"

namespace semsuper::io {

YAML::Node read_yaml(const std::filesystem::path& file) {
  std::string text = read_file(file);
  // OpenCV's FileStorage writes "%YAML:1.0", which is not a YAML directive: blank it out (the
  // line numbers stay).
  if (text.rfind("%YAML:", 0) == 0) text.replace(0, text.find('\n'), "#");
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    std::string where;
    if (!e.mark.is_null())
      where = "line " + std::to_string(e.mark.line + 1) + ", column " +
              std::to_string(e.mark.column + 1) + ": ";
    throw IoError(file, where + (e.msg.empty() ? std::string("not valid YAML") : e.msg));
  }
}

std::string yaml_line(const YAML::Node& node) {
  const YAML::Mark m = node.Mark();
  if (m.is_null() || m.line < 0) return {};
  return "line " + std::to_string(m.line + 1) + ": ";
}

}  // namespace semsuper::io
