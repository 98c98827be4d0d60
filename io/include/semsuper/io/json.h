// JSON (RFC 8259, parsed by nlohmann/json) as a value tree in file order, for camera files, class
// tables, tracks, VIA annotations and configuration. Errors name the file, line and column.
#pragma once
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

namespace semsuper::io {

class JsonValue {
 public:
  using Array = std::vector<JsonValue>;
  using Object = std::vector<std::pair<std::string, JsonValue>>;  // keeps file order

  JsonValue() = default;  // null
  explicit JsonValue(bool b) : v_(b) {}
  explicit JsonValue(double d) : v_(d) {}
  explicit JsonValue(std::string s) : v_(std::move(s)) {}
  explicit JsonValue(Array a) : v_(std::move(a)) {}
  explicit JsonValue(Object o) : v_(std::move(o)) {}

  bool is_null() const { return std::holds_alternative<std::monostate>(v_); }
  bool is_bool() const { return std::holds_alternative<bool>(v_); }
  bool is_number() const { return std::holds_alternative<double>(v_); }
  bool is_string() const { return std::holds_alternative<std::string>(v_); }
  bool is_array() const { return std::holds_alternative<Array>(v_); }
  bool is_object() const { return std::holds_alternative<Object>(v_); }

  /// Typed access; throws std::runtime_error naming `what` when the type differs.
  bool as_bool(std::string_view what = "value") const;
  double as_number(std::string_view what = "value") const;
  /// A number that is an integer in [lo, hi].
  std::int64_t as_int(std::string_view what = "value", std::int64_t lo = INT64_MIN,
                      std::int64_t hi = INT64_MAX) const;
  const std::string& as_string(std::string_view what = "value") const;
  const Array& as_array(std::string_view what = "value") const;
  const Object& as_object(std::string_view what = "value") const;

  /// Member of an object, or nullptr (also when this is not an object).
  const JsonValue* find(std::string_view key) const;
  /// Member that must exist.
  const JsonValue& at(std::string_view key) const;

  const char* type_name() const;

 private:
  std::variant<std::monostate, bool, double, std::string, Array, Object> v_;
};

/// Parses `text`; `source` names it in errors ("camera.json: line 3, column 7: ...").
/// Throws IoError.
JsonValue parse_json(std::string_view text, const std::filesystem::path& source);
/// Reads and parses a file. Throws IoError.
JsonValue read_json(const std::filesystem::path& file);

/// Reads a whole file as bytes/text. Throws IoError naming the file.
std::string read_file(const std::filesystem::path& file);

}  // namespace semsuper::io
