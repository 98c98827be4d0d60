#include "semsuper/io/json.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "semsuper/io/error.h"

namespace semsuper::io {

namespace {

// Builds a JsonValue from nlohmann's SAX events, so values keep their file order and the
// nesting is bounded (JsonValue's destructor recurses).
class Builder final : public nlohmann::json_sax<nlohmann::json> {
 public:
  static constexpr std::size_t kMaxDepth = 200;

  explicit Builder(std::string_view text) : text_(text) {}

  JsonValue take() { return std::move(root_); }
  const std::string& error() const { return error_; }

  bool null() override { return add(JsonValue()); }
  bool boolean(bool b) override { return add(JsonValue(b)); }
  bool number_integer(number_integer_t v) override { return add(JsonValue(double(v))); }
  bool number_unsigned(number_unsigned_t v) override { return add(JsonValue(double(v))); }
  bool number_float(number_float_t v, const string_t&) override { return add(JsonValue(v)); }
  bool string(string_t& s) override { return add(JsonValue(std::move(s))); }
  bool binary(binary_t&) override { return fail("binary values are not JSON"); }
  bool start_object(std::size_t) override { return open(true); }
  bool key(string_t& k) override {
    stack_.back().key = std::move(k);
    return true;
  }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(false); }
  bool end_array() override { return close(); }
  bool parse_error(std::size_t position, const std::string&,
                   const nlohmann::detail::exception& e) override {
    // nlohmann's message: "[json.exception.parse_error.101] parse error at line 1, column 4:
    // syntax error ..."; the position is recomputed here, from the byte offset, for every kind.
    std::string what = e.what();
    if (const auto b = what.find("] "); b != std::string::npos) what = what.substr(b + 2);
    if (what.rfind("parse error", 0) == 0)
      if (const auto c = what.find(": "); c != std::string::npos) what = what.substr(c + 2);
    const std::size_t at = std::min(position > 0 ? position - 1 : 0, text_.size());
    std::size_t line = 1, column = 1;
    for (std::size_t i = 0; i < at; ++i) {
      if (text_[i] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    return fail("line " + std::to_string(line) + ", column " + std::to_string(column) + ": " +
                what);
  }

 private:
  struct Open {
    bool object = false;
    std::string key;
    JsonValue::Array items;
    JsonValue::Object members;
  };

  bool fail(std::string why) {
    error_ = std::move(why);
    return false;
  }
  bool add(JsonValue v) {
    if (stack_.empty())
      root_ = std::move(v);
    else if (stack_.back().object)
      stack_.back().members.emplace_back(std::move(stack_.back().key), std::move(v));
    else
      stack_.back().items.push_back(std::move(v));
    return true;
  }
  bool open(bool object) {
    if (stack_.size() >= kMaxDepth) return fail("nesting deeper than 200 levels");
    stack_.push_back({object, {}, {}, {}});
    return true;
  }
  bool close() {
    Open top = std::move(stack_.back());
    stack_.pop_back();
    return add(top.object ? JsonValue(std::move(top.members)) : JsonValue(std::move(top.items)));
  }

  std::string_view text_;
  std::vector<Open> stack_;
  JsonValue root_;
  std::string error_;
};

[[noreturn]] void type_error(std::string_view what, const char* expected, const char* got) {
  throw std::runtime_error(std::string(what) + " must be " + expected + " (found " + got + ")");
}

}  // namespace

const char* JsonValue::type_name() const {
  switch (v_.index()) {
    case 0:
      return "null";
    case 1:
      return "a boolean";
    case 2:
      return "a number";
    case 3:
      return "a string";
    case 4:
      return "an array";
    default:
      return "an object";
  }
}

bool JsonValue::as_bool(std::string_view what) const {
  if (!is_bool()) type_error(what, "true or false", type_name());
  return std::get<bool>(v_);
}

double JsonValue::as_number(std::string_view what) const {
  if (!is_number()) type_error(what, "a number", type_name());
  const double d = std::get<double>(v_);
  if (!std::isfinite(d)) type_error(what, "a finite number", "an overflowing number");
  return d;
}

std::int64_t JsonValue::as_int(std::string_view what, std::int64_t lo, std::int64_t hi) const {
  const double d = as_number(what);
  if (d != std::floor(d) || d < static_cast<double>(lo) || d > static_cast<double>(hi))
    throw std::runtime_error(std::string(what) + " must be an integer in [" + std::to_string(lo) +
                             ", " + std::to_string(hi) + "] (found " + std::to_string(d) + ")");
  return static_cast<std::int64_t>(d);
}

const std::string& JsonValue::as_string(std::string_view what) const {
  if (!is_string()) type_error(what, "a string", type_name());
  return std::get<std::string>(v_);
}

const JsonValue::Array& JsonValue::as_array(std::string_view what) const {
  if (!is_array()) type_error(what, "an array", type_name());
  return std::get<Array>(v_);
}

const JsonValue::Object& JsonValue::as_object(std::string_view what) const {
  if (!is_object()) type_error(what, "an object", type_name());
  return std::get<Object>(v_);
}

const JsonValue* JsonValue::find(std::string_view key) const {
  if (!is_object()) return nullptr;
  for (const auto& [k, v] : std::get<Object>(v_))
    if (k == key) return &v;
  return nullptr;
}

const JsonValue& JsonValue::at(std::string_view key) const {
  const JsonValue* v = find(key);
  if (!v) throw std::runtime_error("missing key \"" + std::string(key) + "\"");
  return *v;
}

JsonValue parse_json(std::string_view text, const std::filesystem::path& source) {
  Builder builder(text);
  if (!nlohmann::json::sax_parse(text, &builder))
    throw IoError(source, builder.error().empty() ? "not valid JSON" : builder.error());
  return builder.take();
}

std::string read_file(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) throw IoError(file, "no such file");
  if (std::filesystem::is_directory(file, ec)) throw IoError(file, "is a folder, not a file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw IoError(file, "cannot open for reading");
  std::string data((std::istreambuf_iterator<char>(in)), {});
  if (in.bad()) throw IoError(file, "read error");
  return data;
}

JsonValue read_json(const std::filesystem::path& file) {
  return parse_json(read_file(file), file);
}

}  // namespace semsuper::io
