#include "semsuper/io/json.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

#include "semsuper/io/error.h"

namespace semsuper::io {

namespace {

class Parser {
 public:
  Parser(std::string_view text, const std::filesystem::path& source) : s_(text), source_(source) {}

  JsonValue document() {
    skip_space();
    JsonValue v = value(0);
    skip_space();
    if (pos_ != s_.size()) error("unexpected characters after the JSON value");
    return v;
  }

 private:
  [[noreturn]] void error(const std::string& what) const {
    std::size_t line = 1, col = 1;
    for (std::size_t i = 0; i < pos_ && i < s_.size(); ++i) {
      if (s_[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    throw IoError(source_,
                  "line " + std::to_string(line) + ", column " + std::to_string(col) + ": " + what);
  }

  void skip_space() {
    while (pos_ < s_.size() &&
           (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' || s_[pos_] == '\r'))
      ++pos_;
  }

  bool consume(std::string_view word) {
    if (s_.substr(pos_, word.size()) != word) return false;
    pos_ += word.size();
    return true;
  }

  JsonValue value(int depth) {
    if (depth > 200) error("nesting deeper than 200 levels");
    if (pos_ >= s_.size()) error("unexpected end of input");
    const char c = s_[pos_];
    if (c == '{') return object(depth);
    if (c == '[') return array(depth);
    if (c == '"') return JsonValue(string());
    if (consume("true")) return JsonValue(true);
    if (consume("false")) return JsonValue(false);
    if (consume("null")) return JsonValue();
    if (c == '-' || (c >= '0' && c <= '9')) return JsonValue(number());
    error(std::string("unexpected character '") + c + "'");
  }

  JsonValue object(int depth) {
    ++pos_;  // {
    JsonValue::Object members;
    skip_space();
    if (pos_ < s_.size() && s_[pos_] == '}') {
      ++pos_;
      return JsonValue(std::move(members));
    }
    for (;;) {
      skip_space();
      if (pos_ >= s_.size() || s_[pos_] != '"') error("expected a string key");
      std::string key = string();
      skip_space();
      if (pos_ >= s_.size() || s_[pos_] != ':') error("expected ':' after key \"" + key + "\"");
      ++pos_;
      skip_space();
      members.emplace_back(std::move(key), value(depth + 1));
      skip_space();
      if (pos_ < s_.size() && s_[pos_] == ',') {
        ++pos_;
        continue;
      }
      if (pos_ < s_.size() && s_[pos_] == '}') {
        ++pos_;
        return JsonValue(std::move(members));
      }
      error("expected ',' or '}' in object");
    }
  }

  JsonValue array(int depth) {
    ++pos_;  // [
    JsonValue::Array items;
    skip_space();
    if (pos_ < s_.size() && s_[pos_] == ']') {
      ++pos_;
      return JsonValue(std::move(items));
    }
    for (;;) {
      skip_space();
      items.push_back(value(depth + 1));
      skip_space();
      if (pos_ < s_.size() && s_[pos_] == ',') {
        ++pos_;
        continue;
      }
      if (pos_ < s_.size() && s_[pos_] == ']') {
        ++pos_;
        return JsonValue(std::move(items));
      }
      error("expected ',' or ']' in array");
    }
  }

  static void append_utf8(std::string& out, std::uint32_t cp) {
    if (cp < 0x80) {
      out += static_cast<char>(cp);
    } else if (cp < 0x800) {
      out += static_cast<char>(0xC0 | (cp >> 6));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
      out += static_cast<char>(0xE0 | (cp >> 12));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
      out += static_cast<char>(0xF0 | (cp >> 18));
      out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    }
  }

  std::uint32_t hex4() {
    if (pos_ + 4 > s_.size()) error("truncated \\u escape");
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) {
      const char h = s_[pos_++];
      v <<= 4;
      if (h >= '0' && h <= '9')
        v |= static_cast<std::uint32_t>(h - '0');
      else if (h >= 'a' && h <= 'f')
        v |= static_cast<std::uint32_t>(h - 'a' + 10);
      else if (h >= 'A' && h <= 'F')
        v |= static_cast<std::uint32_t>(h - 'A' + 10);
      else
        error("bad hex digit in \\u escape");
    }
    return v;
  }

  std::string string() {
    ++pos_;  // "
    std::string out;
    for (;;) {
      if (pos_ >= s_.size()) error("unterminated string");
      const char c = s_[pos_++];
      if (c == '"') return out;
      if (static_cast<unsigned char>(c) < 0x20) error("control character in string");
      if (c != '\\') {
        out += c;
        continue;
      }
      if (pos_ >= s_.size()) error("unterminated escape");
      const char e = s_[pos_++];
      switch (e) {
        case '"':
          out += '"';
          break;
        case '\\':
          out += '\\';
          break;
        case '/':
          out += '/';
          break;
        case 'b':
          out += '\b';
          break;
        case 'f':
          out += '\f';
          break;
        case 'n':
          out += '\n';
          break;
        case 'r':
          out += '\r';
          break;
        case 't':
          out += '\t';
          break;
        case 'u': {
          std::uint32_t cp = hex4();
          if (cp >= 0xD800 && cp < 0xDC00) {  // surrogate pair
            if (!consume("\\u")) error("unpaired surrogate in \\u escape");
            const std::uint32_t lo = hex4();
            if (lo < 0xDC00 || lo >= 0xE000) error("bad low surrogate in \\u escape");
            cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
          }
          append_utf8(out, cp);
          break;
        }
        default:
          error(std::string("unknown escape \\") + e);
      }
    }
  }

  double number() {
    const std::size_t start = pos_;
    if (s_[pos_] == '-') ++pos_;
    auto digits = [&] {
      const std::size_t d0 = pos_;
      while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') ++pos_;
      return pos_ > d0;
    };
    if (!digits()) error("bad number");
    if (pos_ < s_.size() && s_[pos_] == '.') {
      ++pos_;
      if (!digits()) error("bad number: digits expected after '.'");
    }
    if (pos_ < s_.size() && (s_[pos_] == 'e' || s_[pos_] == 'E')) {
      ++pos_;
      if (pos_ < s_.size() && (s_[pos_] == '+' || s_[pos_] == '-')) ++pos_;
      if (!digits()) error("bad number: digits expected in exponent");
    }
    const std::string text(s_.substr(start, pos_ - start));
    return std::strtod(text.c_str(), nullptr);  // overflow gives inf, caught by users' checks
  }

  std::string_view s_;
  const std::filesystem::path& source_;
  std::size_t pos_ = 0;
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
  return Parser(text, source).document();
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
