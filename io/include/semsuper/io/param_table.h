// A table of one struct's parameters: per parameter its dotted key, its command-line option, its
// help and how it is read, checked and written as text. The tracker's table
// (tracker/params.h), the tool's, the stereo matcher's and the dataset's are built from these
// entries, so that their options, ROS parameters, configuration keys and help lines come from one
// place and share one parser (numbers, integers, booleans, choices) and one error form:
// "KEY: 'VALUE' is not a number".
#pragma once
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace semsuper::io::param {

/// The shortest text that reads back to the same value (in the value's own precision).
std::string number_text(double v);
std::string number_text(float v);
/// Text -> value, or std::invalid_argument "KEY: 'V' is not a number" (finite decimal numbers
/// only), "... is not a non-negative integer" (at most `max`), "... is not an integer",
/// "... is not a boolean (true / false, on / off)" (true/on/1/yes, false/off/0/no).
double parse_number(std::string_view key, std::string_view v);
std::uint64_t parse_integer(std::string_view key, std::string_view v, double max = 4e9);
std::int64_t parse_signed(std::string_view key, std::string_view v);
bool parse_bool(std::string_view key, std::string_view v);
/// "a, b or c": the alternatives of a choice, for its error.
std::string alternatives(const std::vector<std::string>& names);

/// A closed range a value must lie in (the check of one entry); empty: any value.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  std::string unit;  ///< named in the error ("px")
};
/// Throws std::invalid_argument "KEY: 'V' is not in LO..HI UNIT" when v is outside.
void check_range(std::string_view key, std::string_view text, double v, const Range& range);

/// One parameter of a struct S.
template <class S>
struct Entry {
  std::string key;         ///< dotted name ("stereo.block_size"; ROS: ~stereo/block_size)
  std::string type;        ///< "number", "integer", "boolean", "text" or "a|b|c" (a choice)
  std::string help;        ///< the option's help line
  std::string option;      ///< command-line option without the dashes; empty: none
  std::string value_name;  ///< in --help: "N", "PX"; booleans "on|off", choices their names
  /// The option's default in --help; empty: the default S's value (booleans as on / off).
  std::string default_text;
  std::function<std::string(const S&)> get;  ///< numbers in their shortest exact form
  /// Parses and checks the text; throws std::invalid_argument "KEY: reason".
  std::function<void(S&, std::string_view)> set;

  /// The option's default for --help.
  std::string default_value() const {
    if (!default_text.empty()) return default_text;
    const std::string v = get(S{});
    if (type == "boolean") return v == "true" ? "on" : "off";
    return v;
  }
};

/// Builders. `ref(s)` gives the field of an S or const S (a member, or a member of a member).
template <class S, class T, class Ref>
Entry<S> number_entry(std::string key, Ref ref, std::string help, Range range = {},
                      bool non_negative_integer = false) {
  Entry<S> e;
  e.key = key;
  e.type = std::is_integral_v<T> ? "integer" : "number";
  e.help = std::move(help);
  e.get = [ref](const S& s) {
    if constexpr (std::is_integral_v<T>)
      return std::to_string(ref(s));
    else
      return number_text(ref(s));
  };
  e.set = [ref, key, range, non_negative_integer](S& s, std::string_view v) {
    double d = 0;
    if constexpr (std::is_integral_v<T>) {
      if (non_negative_integer || std::is_unsigned_v<T>) {
        const double max = std::min(4e9, static_cast<double>(std::numeric_limits<T>::max()));
        d = static_cast<double>(parse_integer(key, v, max));
      } else {
        d = static_cast<double>(parse_signed(key, v));
        if (d < static_cast<double>(std::numeric_limits<T>::min()) ||
            d > static_cast<double>(std::numeric_limits<T>::max()))
          throw std::invalid_argument(key + ": '" + std::string(v) + "' is not an integer");
      }
    } else {
      d = parse_number(key, v);
    }
    check_range(key, v, d, range);
    ref(s) = static_cast<T>(d);
  };
  return e;
}

/// A number (integral fields: an integer; unsigned ones non-negative).
template <class S, class T>
Entry<S> number(std::string key, T S::*field, std::string help, Range range = {}) {
  return number_entry<S, T>(
      std::move(key), [field](auto& s) -> auto& { return s.*field; }, std::move(help),
      std::move(range));
}
template <class S, class G, class T>
Entry<S> number(std::string key, G S::*group, T G::*field, std::string help, Range range = {}) {
  return number_entry<S, T>(
      std::move(key), [ group, field ](auto& s) -> auto& { return s.*group.*field; },
      std::move(help), std::move(range));
}
/// A non-negative integer, whatever the field's signedness.
template <class S, class T>
Entry<S> integer(std::string key, T S::*field, std::string help, Range range = {}) {
  return number_entry<S, T>(
      std::move(key), [field](auto& s) -> auto& { return s.*field; }, std::move(help),
      std::move(range), true);
}

template <class S, class Ref>
Entry<S> boolean_entry(std::string key, Ref ref, std::string help) {
  Entry<S> e;
  e.key = key;
  e.type = "boolean";
  e.help = std::move(help);
  e.value_name = "on|off";
  e.get = [ref](const S& s) { return std::string(ref(s) ? "true" : "false"); };
  e.set = [ref, key](S& s, std::string_view v) { ref(s) = parse_bool(key, v); };
  return e;
}
template <class S>
Entry<S> boolean(std::string key, bool S::*field, std::string help) {
  return boolean_entry<S>(
      std::move(key), [field](auto& s) -> auto& { return s.*field; }, std::move(help));
}
template <class S, class G>
Entry<S> boolean(std::string key, G S::*group, bool G::*field, std::string help) {
  return boolean_entry<S>(
      std::move(key), [ group, field ](auto& s) -> auto& { return s.*group.*field; },
      std::move(help));
}

/// One of a few named values (an enum, or a string field whose values are fixed).
template <class S, class E, class Ref>
Entry<S> choice_entry(std::string key, Ref ref, std::vector<std::pair<std::string, E>> names,
                      std::string help) {
  Entry<S> e;
  e.key = key;
  std::vector<std::string> list;
  for (std::size_t i = 0; i < names.size(); ++i) {
    e.type += (i ? "|" : "") + names[i].first;
    list.push_back(names[i].first);
  }
  e.value_name = e.type;
  e.help = std::move(help);
  e.get = [ref, names](const S& s) {
    for (const auto& [name, value] : names)
      if (ref(s) == value) return name;
    return names.front().first;
  };
  e.set = [ref, names, key, alt = alternatives(list)](S& s, std::string_view v) {
    for (const auto& [name, value] : names)
      if (v == name) {
        ref(s) = value;
        return;
      }
    throw std::invalid_argument(key + ": '" + std::string(v) + "' is not " + alt);
  };
  return e;
}
template <class S, class E>
Entry<S> choice(std::string key, E S::*field, std::vector<std::pair<std::string, E>> names,
                std::string help) {
  return choice_entry<S, E>(
      std::move(key), [field](auto& s) -> auto& { return s.*field; }, std::move(names),
      std::move(help));
}
template <class S, class G, class E>
Entry<S> choice(std::string key, G S::*group, E G::*field,
                std::vector<std::pair<std::string, E>> names, std::string help) {
  return choice_entry<S, E>(
      std::move(key), [ group, field ](auto& s) -> auto& { return s.*group.*field; },
      std::move(names), std::move(help));
}

/// Free text (names, paths), stored as it is given; T is std::string or std::filesystem::path.
template <class S, class T>
Entry<S> text(std::string key, T S::*field, std::string help) {
  Entry<S> e;
  e.key = std::move(key);
  e.type = "text";
  e.help = std::move(help);
  e.get = [field](const S& s) {
    if constexpr (std::is_same_v<T, std::string>)
      return s.*field;
    else
      return (s.*field).string();
  };
  e.set = [field](S& s, std::string_view v) { s.*field = T(std::string(v)); };
  return e;
}

/// `e` with its command-line option, value name (kept for booleans and choices when empty) and
/// --help default (empty: the struct's).
template <class S>
Entry<S> with_option(Entry<S> e, std::string option, std::string value_name = {},
                     std::string default_text = {}) {
  e.option = std::move(option);
  if (!value_name.empty()) e.value_name = std::move(value_name);
  e.default_text = std::move(default_text);
  return e;
}

/// The entries of one struct, found by key; `group` is their keys' first part ("stereo").
template <class S>
struct Table {
  std::string group;
  std::vector<Entry<S>> entries;

  /// The entry of `key`, or nullptr.
  const Entry<S>* find(std::string_view key) const {
    for (const auto& e : entries)
      if (e.key == key) return &e;
    return nullptr;
  }
  /// Throws std::invalid_argument: an unknown key (with the table's keys), or the entry's error.
  void set(S& s, std::string_view key, std::string_view value) const {
    const auto* e = find(key);
    if (!e) {
      std::string keys;
      for (const auto& k : entries) keys += (keys.empty() ? "" : ", ") + k.key;
      throw std::invalid_argument("unknown parameter '" + std::string(key) + "' (the " + group +
                                  " parameters: " + keys + ")");
    }
    e->set(s, value);
  }
  std::string get(const S& s, std::string_view key) const {
    const auto* e = find(key);
    if (!e) throw std::invalid_argument("unknown parameter '" + std::string(key) + "'");
    return e->get(s);
  }
  /// Whether `key` is one of this table's group ("stereo.x" for the group "stereo").
  bool owns(std::string_view key) const {
    return key.size() > group.size() && key.substr(0, group.size()) == group &&
           key[group.size()] == '.';
  }
};

}  // namespace semsuper::io::param
