// The parsing every parameter table shares (param_table.h).
#include "semsuper/io/param_table.h"

#include <charconv>

namespace semsuper::io::param {

namespace {
template <class T>
std::string shortest(T v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}
[[noreturn]] void refuse(std::string_view key, std::string_view v, const std::string& why) {
  throw std::invalid_argument(std::string(key) + ": '" + std::string(v) + "' " + why);
}
}  // namespace

std::string number_text(double v) {
  return shortest(v);
}
std::string number_text(float v) {
  return shortest(v);
}

double parse_number(std::string_view key, std::string_view v) {
  double d = 0;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), d);
  if (r.ec != std::errc() || r.ptr != v.data() + v.size() || !std::isfinite(d))
    refuse(key, v, "is not a number");
  return d;
}

std::uint64_t parse_integer(std::string_view key, std::string_view v, double max) {
  const double d = parse_number(key, v);
  if (d < 0 || d != std::floor(d) || d > max) refuse(key, v, "is not a non-negative integer");
  return static_cast<std::uint64_t>(d);
}

std::int64_t parse_signed(std::string_view key, std::string_view v) {
  const double d = parse_number(key, v);
  if (d != std::floor(d) || std::abs(d) > 2e9) refuse(key, v, "is not an integer");
  return static_cast<std::int64_t>(d);
}

bool parse_bool(std::string_view key, std::string_view v) {
  if (v == "true" || v == "on" || v == "1" || v == "yes") return true;
  if (v == "false" || v == "off" || v == "0" || v == "no") return false;
  refuse(key, v, "is not a boolean (true / false, on / off)");
}

std::string alternatives(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i)
    out += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
  return out;
}

void check_range(std::string_view key, std::string_view text, double v, const Range& range) {
  if (v >= range.lo && v <= range.hi) return;
  // Whole bounds as integers (1..1000000, not 1..1e+06).
  const auto bound = [](double b) {
    return b == std::floor(b) && std::abs(b) < 1e15 ? std::to_string(static_cast<long long>(b))
                                                    : number_text(b);
  };
  std::string bounds;
  if (std::isinf(range.hi))
    bounds = "is not >= " + bound(range.lo);
  else if (std::isinf(range.lo))
    bounds = "is not <= " + bound(range.hi);
  else
    bounds = "is not in " + bound(range.lo) + ".." + bound(range.hi);
  refuse(key, text, bounds + (range.unit.empty() ? "" : " " + range.unit));
}

}  // namespace semsuper::io::param
