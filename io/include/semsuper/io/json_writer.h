// JSON for run summaries, timings and metrics: a streaming interface over nlohmann/json.
#pragma once
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace semsuper::io {

/// Builds compact-but-readable JSON. Usage:
///   JsonWriter j; j.begin_object(); j.key("fps").value(12.5); j.end_object(); j.str();
/// Non-finite numbers are written as null (JSON has no NaN).
class JsonWriter {
 public:
  JsonWriter();
  ~JsonWriter();
  JsonWriter(JsonWriter&&) noexcept;
  JsonWriter& operator=(JsonWriter&&) noexcept;

  JsonWriter& begin_object();
  JsonWriter& end_object();
  JsonWriter& begin_array();
  JsonWriter& end_array();
  JsonWriter& key(std::string_view name);
  JsonWriter& value(std::string_view s);
  JsonWriter& value(const char* s) { return value(std::string_view(s)); }
  JsonWriter& value(double v);
  JsonWriter& value(std::int64_t v);
  JsonWriter& value(std::uint64_t v);
  JsonWriter& value(int v) { return value(static_cast<std::int64_t>(v)); }
  JsonWriter& value(unsigned v) { return value(static_cast<std::uint64_t>(v)); }
  JsonWriter& value(bool v);
  JsonWriter& null();
  /// The document, indented by two spaces; throws std::logic_error while objects or arrays
  /// are still open.
  const std::string& str() const;

  struct Tree;

 private:
  std::unique_ptr<Tree> tree_;
  std::optional<std::string> key_;  // given, its value not yet
  mutable std::string out_;
};

/// JSON string literal for `s`, with quotes and escapes.
std::string json_quote(std::string_view s);

}  // namespace semsuper::io
