#include "semsuper/io/json_writer.h"

#include <cmath>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace semsuper::io {

using Json = nlohmann::ordered_json;

struct JsonWriter::Tree {
  Json root;
  std::vector<Json*> open;  // the containers begun and not yet ended, outermost first
  bool has_root = false;
};

JsonWriter::JsonWriter() : tree_(std::make_unique<Tree>()) {}
JsonWriter::~JsonWriter() = default;
JsonWriter::JsonWriter(JsonWriter&&) noexcept = default;
JsonWriter& JsonWriter::operator=(JsonWriter&&) noexcept = default;

namespace {
void add(JsonWriter::Tree& t, std::optional<std::string>& key, Json v, bool container) {
  Json* slot = nullptr;
  if (t.open.empty()) {
    if (t.has_root) throw std::logic_error("JsonWriter: more than one top-level value");
    t.root = std::move(v);
    t.has_root = true;
    slot = &t.root;
  } else if (t.open.back()->is_object()) {
    if (!key) throw std::logic_error("JsonWriter: value in an object needs a key");
    slot = &((*t.open.back())[*key] = std::move(v));
    key.reset();
  } else {
    t.open.back()->push_back(std::move(v));
    slot = &t.open.back()->back();
  }
  if (container) t.open.push_back(slot);
}
}  // namespace

JsonWriter& JsonWriter::begin_object() {
  add(*tree_, key_, Json::object(), true);
  return *this;
}

JsonWriter& JsonWriter::begin_array() {
  add(*tree_, key_, Json::array(), true);
  return *this;
}

JsonWriter& JsonWriter::end_object() {
  if (tree_->open.empty() || !tree_->open.back()->is_object() || key_)
    throw std::logic_error("JsonWriter: end_object without an open object");
  tree_->open.pop_back();
  return *this;
}

JsonWriter& JsonWriter::end_array() {
  if (tree_->open.empty() || !tree_->open.back()->is_array())
    throw std::logic_error("JsonWriter: end_array without an open array");
  tree_->open.pop_back();
  return *this;
}

JsonWriter& JsonWriter::key(std::string_view name) {
  if (tree_->open.empty() || !tree_->open.back()->is_object() || key_)
    throw std::logic_error("JsonWriter: key outside an object");
  key_ = std::string(name);
  return *this;
}

JsonWriter& JsonWriter::value(std::string_view s) {
  add(*tree_, key_, Json(std::string(s)), false);
  return *this;
}

JsonWriter& JsonWriter::value(double v) {
  // Integral values are written without a fraction ("5000", not "5000.0"); NaN and infinities
  // as null (JSON has neither).
  if (!std::isfinite(v))
    add(*tree_, key_, Json(), false);
  else if (v == std::floor(v) && std::abs(v) < 9.007199254740992e15)
    add(*tree_, key_, Json(static_cast<std::int64_t>(v)), false);
  else
    add(*tree_, key_, Json(v), false);
  return *this;
}

JsonWriter& JsonWriter::value(std::int64_t v) {
  add(*tree_, key_, Json(v), false);
  return *this;
}

JsonWriter& JsonWriter::value(std::uint64_t v) {
  add(*tree_, key_, Json(v), false);
  return *this;
}

JsonWriter& JsonWriter::value(bool v) {
  add(*tree_, key_, Json(v), false);
  return *this;
}

JsonWriter& JsonWriter::null() {
  add(*tree_, key_, Json(), false);
  return *this;
}

const std::string& JsonWriter::str() const {
  if (!tree_->open.empty() || key_) throw std::logic_error("JsonWriter: document not finished");
  if (!tree_->has_root) return out_;  // nothing written: ""
  // Strings that are not UTF-8 (a path in another encoding) get U+FFFD rather than an error.
  out_ = tree_->root.dump(2, ' ', false, Json::error_handler_t::replace);
  return out_;
}

std::string json_quote(std::string_view s) {
  return Json(std::string(s)).dump(-1, ' ', false, Json::error_handler_t::replace);
}

}  // namespace semsuper::io
