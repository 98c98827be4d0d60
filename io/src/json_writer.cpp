#include "semsuper/io/json_writer.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace semsuper::io {

std::string json_quote(std::string_view s) {
  std::string out = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += ch;
        }
    }
  }
  return out + "\"";
}

void JsonWriter::newline() {
  out_ += '\n';
  out_.append(2 * kinds_.size(), ' ');
}

void JsonWriter::before_value() {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (!kinds_.empty()) {
    if (kinds_.back() == '{') throw std::logic_error("JsonWriter: value in an object needs a key");
    if (!first_.back()) out_ += ',';
    first_.back() = false;
    newline();
  } else if (!out_.empty()) {
    throw std::logic_error("JsonWriter: more than one top-level value");
  }
}

JsonWriter& JsonWriter::begin_object() {
  before_value();
  out_ += '{';
  kinds_.push_back('{');
  first_.push_back(true);
  return *this;
}

JsonWriter& JsonWriter::begin_array() {
  before_value();
  out_ += '[';
  kinds_.push_back('[');
  first_.push_back(true);
  return *this;
}

JsonWriter& JsonWriter::end_object() {
  if (kinds_.empty() || kinds_.back() != '{' || after_key_)
    throw std::logic_error("JsonWriter: end_object without an open object");
  const bool empty = first_.back();
  kinds_.pop_back();
  first_.pop_back();
  if (!empty) newline();
  out_ += '}';
  return *this;
}

JsonWriter& JsonWriter::end_array() {
  if (kinds_.empty() || kinds_.back() != '[')
    throw std::logic_error("JsonWriter: end_array without an open array");
  const bool empty = first_.back();
  kinds_.pop_back();
  first_.pop_back();
  if (!empty) newline();
  out_ += ']';
  return *this;
}

JsonWriter& JsonWriter::key(std::string_view name) {
  if (kinds_.empty() || kinds_.back() != '{' || after_key_)
    throw std::logic_error("JsonWriter: key outside an object");
  if (!first_.back()) out_ += ',';
  first_.back() = false;
  newline();
  out_ += json_quote(name);
  out_ += ": ";
  after_key_ = true;
  return *this;
}

JsonWriter& JsonWriter::value(std::string_view s) {
  before_value();
  out_ += json_quote(s);
  return *this;
}

JsonWriter& JsonWriter::value(double v) {
  before_value();
  if (!std::isfinite(v)) {
    out_ += "null";
  } else {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    out_ += buf;
  }
  return *this;
}

JsonWriter& JsonWriter::value(std::int64_t v) {
  before_value();
  out_ += std::to_string(v);
  return *this;
}

JsonWriter& JsonWriter::value(std::uint64_t v) {
  before_value();
  out_ += std::to_string(v);
  return *this;
}

JsonWriter& JsonWriter::value(bool v) {
  before_value();
  out_ += v ? "true" : "false";
  return *this;
}

JsonWriter& JsonWriter::null() {
  before_value();
  out_ += "null";
  return *this;
}

const std::string& JsonWriter::str() const {
  if (!kinds_.empty() || after_key_) throw std::logic_error("JsonWriter: document not finished");
  return out_;
}

}  // namespace semsuper::io
