// A restricted unpickler: the opcodes of protocols 2-5 that np.save(allow_pickle=True) emits for
// dicts / lists / tuples of numbers, strings and numeric arrays. Only numpy's array
// reconstruction globals are accepted; nothing is ever executed.
#include <algorithm>
#include <cctype>
#include <cstring>
#include <string>

#include "semsuper/io/error.h"
#include "semsuper/io/npy.h"

namespace semsuper::io {

const PyValue* PyValue::find(std::string_view key) const {
  if (kind != Kind::dict) return nullptr;
  for (const auto& [k, v] : dict)
    if (k->kind == Kind::str && k->text == key) return v.get();
  return nullptr;
}

const char* PyValue::kind_name() const {
  switch (kind) {
    case Kind::none:
      return "None";
    case Kind::boolean:
      return "bool";
    case Kind::integer:
      return "int";
    case Kind::real:
      return "float";
    case Kind::str:
      return "str";
    case Kind::bytes:
      return "bytes";
    case Kind::list:
      return "list";
    case Kind::tuple:
      return "tuple";
    case Kind::dict:
      return "dict";
    case Kind::ndarray:
      return "numpy array";
    case Kind::global:
      return "class";
    case Kind::dtype:
      return "numpy dtype";
    case Kind::mark:
      return "mark";
  }
  return "?";
}

namespace {

using Kind = PyValue::Kind;

PyPtr make(Kind k) {
  auto v = std::make_shared<PyValue>();
  v->kind = k;
  return v;
}

class Unpickler {
 public:
  Unpickler(std::span<const std::byte> b, const std::filesystem::path& source)
      : b_(b), source_(source) {}

  PyPtr run() {
    for (;;) {
      if (pos_ >= b_.size()) fail("truncated pickle (no STOP opcode)");
      const std::size_t at = pos_;
      const auto op = static_cast<unsigned char>(b_[pos_++]);
      switch (op) {
        case 0x80:
          u8();
          break;  // PROTO
        case 0x95:
          bytes_n(8);
          break;     // FRAME (length only; data follows inline)
        case '.': {  // STOP
          if (stack_.size() != 1)
            fail("malformed pickle (stack has " + std::to_string(stack_.size()) +
                 " items at STOP)");
          return stack_.back();
        }
        case 'N':
          push(make(Kind::none));
          break;
        case 0x88:
          push_bool(true);
          break;  // NEWTRUE
        case 0x89:
          push_bool(false);
          break;  // NEWFALSE
        case 'K':
          push_int(u8());
          break;  // BININT1
        case 'M':
          push_int(static_cast<std::int64_t>(uint_n(2)));
          break;  // BININT2
        case 'J':
          push_int(static_cast<std::int32_t>(uint_n(4)));
          break;      // BININT
        case 0x8a: {  // LONG1
          const std::size_t n = u8();
          if (n > 8) fail("integer too large");
          const auto raw = bytes_n(n);
          std::int64_t v = 0;
          for (std::size_t i = 0; i < n; ++i)
            v |= static_cast<std::int64_t>(std::to_integer<std::uint8_t>(raw[i])) << (8 * i);
          if (n > 0 && n < 8 && (std::to_integer<std::uint8_t>(raw[n - 1]) & 0x80))
            v -= std::int64_t{1} << (8 * n);
          push_int(v);
          break;
        }
        case 'G': {  // BINFLOAT (big endian double)
          const auto raw = bytes_n(8);
          std::uint64_t bits = 0;
          for (int i = 0; i < 8; ++i) bits = (bits << 8) | std::to_integer<std::uint8_t>(raw[i]);
          auto v = make(Kind::real);
          std::memcpy(&v->real, &bits, 8);
          push(v);
          break;
        }
        case 'C':
          push_bytes(Kind::bytes, u8());
          break;  // SHORT_BINBYTES
        case 'B':
          push_bytes(Kind::bytes, uint_n(4));
          break;  // BINBYTES
        case 0x8e:
          push_bytes(Kind::bytes, uint_n(8));
          break;  // BINBYTES8
        case 0x96:
          push_bytes(Kind::bytes, uint_n(8));
          break;  // BYTEARRAY8
        case 0x8c:
          push_bytes(Kind::str, u8());
          break;  // SHORT_BINUNICODE
        case 'X':
          push_bytes(Kind::str, uint_n(4));
          break;  // BINUNICODE
        case 0x8d:
          push_bytes(Kind::str, uint_n(8));
          break;  // BINUNICODE8
        case 'U':
          push_bytes(Kind::str, u8());
          break;  // SHORT_BINSTRING (py2 str)
        case 'T':
          push_bytes(Kind::str, uint_n(4));
          break;  // BINSTRING
        case ')':
          push(make(Kind::tuple));
          break;  // EMPTY_TUPLE
        case ']':
          push(make(Kind::list));
          break;  // EMPTY_LIST
        case '}':
          push(make(Kind::dict));
          break;  // EMPTY_DICT
        case '(':
          push(make(Kind::mark));
          break;  // MARK
        case 0x85:
          tuple_n(1);
          break;  // TUPLE1
        case 0x86:
          tuple_n(2);
          break;  // TUPLE2
        case 0x87:
          tuple_n(3);
          break;  // TUPLE3
        case 't': {
          auto t = make(Kind::tuple);
          t->items = pop_to_mark();
          contain(t, t->items);
          push(t);
          break;
        }  // TUPLE
        case 'l': {
          auto l = make(Kind::list);
          l->items = pop_to_mark();
          contain(l, l->items);
          push(l);
          break;
        }  // LIST
        case 'd': {
          auto d = make(Kind::dict);
          set_items(d, pop_to_mark());
          push(d);
          break;
        }  // DICT
        case 'a': {
          auto v = pop();
          auto l = list_top();
          l->items.push_back(v);
          contain(l, {v});
          break;
        }  // APPEND
        case 'e': {
          auto items = pop_to_mark();
          auto l = list_top();
          l->items.insert(l->items.end(), items.begin(), items.end());
          contain(l, items);
          break;
        }  // APPENDS
        case 's': {
          auto v = pop();
          auto k = pop();
          set_items(dict_top(), {k, v});
          break;
        }  // SETITEM
        case 'u': {
          auto items = pop_to_mark();
          set_items(dict_top(), items);
          break;
        }  // SETITEMS
        case 'q':
          memo_put(u8());
          break;  // BINPUT
        case 'r':
          memo_put(uint_n(4));
          break;  // LONG_BINPUT
        case 0x94:
          memo_put(memo_.size());
          break;  // MEMOIZE
        case 'h':
          memo_get(u8());
          break;  // BINGET
        case 'j':
          memo_get(uint_n(4));
          break;     // LONG_BINGET
        case 'c': {  // GLOBAL "module\nname\n"
          const std::string module = line(), name = line();
          push(global(module, name));
          break;
        }
        case 0x93: {  // STACK_GLOBAL
          auto name = pop(), module = pop();
          if (name->kind != Kind::str || module->kind != Kind::str) fail("malformed STACK_GLOBAL");
          push(global(module->text, name->text));
          break;
        }
        case 'R': {  // REDUCE
          auto args = pop(), callable = pop();
          push(reduce(callable, args));
          break;
        }
        case 0x81: {  // NEWOBJ
          auto args = pop(), cls = pop();
          push(reduce(cls, args));
          break;
        }
        case 'b': {  // BUILD
          auto state = pop();
          if (state.get() == top().get()) fail("malformed pickle (object is its own state)");
          build(top(), state);
          break;
        }
        default: {
          char hex[8];
          std::snprintf(hex, sizeof hex, "0x%02x", op);
          fail(std::string("unsupported pickle opcode ") + hex + " at byte " + std::to_string(at) +
               " (semsuper reads the pickles numpy writes for dicts of arrays)");
        }
      }
    }
  }

 private:
  [[noreturn]] void fail(const std::string& why) const { throw IoError(source_, why); }

  std::size_t u8() {
    if (pos_ >= b_.size()) fail("truncated pickle");
    return std::to_integer<std::size_t>(b_[pos_++]);
  }
  std::uint64_t uint_n(int n) {
    if (pos_ + static_cast<std::size_t>(n) > b_.size()) fail("truncated pickle");
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= std::to_integer<std::uint64_t>(b_[pos_ + i]) << (8 * i);
    pos_ += static_cast<std::size_t>(n);
    return v;
  }
  std::span<const std::byte> bytes_n(std::uint64_t n) {
    if (n > b_.size() - pos_) fail("truncated pickle (a string or buffer runs past the end)");
    auto s = b_.subspan(pos_, static_cast<std::size_t>(n));
    pos_ += static_cast<std::size_t>(n);
    return s;
  }
  std::string line() {
    std::string s;
    while (pos_ < b_.size() && b_[pos_] != std::byte{'\n'}) s += static_cast<char>(b_[pos_++]);
    if (pos_ >= b_.size()) fail("truncated pickle");
    ++pos_;
    return s;
  }

  void push(PyPtr v) {
    if (stack_.size() > 1'000'000) fail("pickle stack too deep");
    stack_.push_back(std::move(v));
  }
  void push_bool(bool b) {
    auto v = make(Kind::boolean);
    v->integer = b;
    push(v);
  }
  void push_int(std::int64_t i) {
    auto v = make(Kind::integer);
    v->integer = i;
    push(v);
  }
  void push_bytes(Kind k, std::uint64_t n) {
    auto s = bytes_n(n);
    auto v = make(k);
    v->text.assign(reinterpret_cast<const char*>(s.data()), s.size());
    push(v);
  }
  PyPtr pop() {
    if (stack_.empty() || stack_.back()->kind == Kind::mark)
      fail("malformed pickle (stack underflow)");
    auto v = stack_.back();
    stack_.pop_back();
    return v;
  }
  const PyPtr& top() const {
    if (stack_.empty()) fail("malformed pickle (empty stack)");
    return stack_.back();
  }
  PyPtr list_top() {
    const auto& t = top();
    if (t->kind != Kind::list)
      fail("malformed pickle (APPEND to a " + std::string(t->kind_name()) + ")");
    return t;
  }
  PyPtr dict_top() {
    const auto& t = top();
    if (t->kind != Kind::dict)
      fail("malformed pickle (SETITEM on a " + std::string(t->kind_name()) + ")");
    return t;
  }
  std::vector<PyPtr> pop_to_mark() {
    std::vector<PyPtr> items;
    for (;;) {
      if (stack_.empty()) fail("malformed pickle (no MARK)");
      auto v = stack_.back();
      stack_.pop_back();
      if (v->kind == Kind::mark) break;
      items.push_back(v);
    }
    return {items.rbegin(), items.rend()};
  }
  void tuple_n(std::size_t n) {
    auto t = make(Kind::tuple);
    t->items.resize(n);
    for (std::size_t i = n; i-- > 0;) t->items[i] = pop();
    contain(t, t->items);
    push(t);
  }
  // Bounds nesting, so that neither parsing nor destruction can recurse without limit.
  void contain(const PyPtr& parent, const std::vector<PyPtr>& children) {
    for (const auto& c : children) parent->depth = std::max(parent->depth, c->depth + 1);
    if (parent->depth > 100) fail("pickle nests deeper than 100 levels");
  }
  void set_items(const PyPtr& d, const std::vector<PyPtr>& kv) {
    if (kv.size() % 2) fail("malformed pickle (odd number of dict items)");
    for (std::size_t i = 0; i < kv.size(); i += 2) d->dict.emplace_back(kv[i], kv[i + 1]);
    contain(d, kv);
  }
  void memo_put(std::size_t index) {
    const auto& v = top();
    if (index > b_.size()) fail("malformed pickle (memo index beyond the pickle's size)");
    if (memo_.size() <= index) memo_.resize(index + 1);
    memo_[index] = v;
  }
  void memo_get(std::size_t index) {
    if (index >= memo_.size() || !memo_[index]) fail("malformed pickle (unknown memo entry)");
    push(memo_[index]);
  }

  PyPtr global(const std::string& module, const std::string& name) {
    const std::string full = module + "." + name;
    static const char* allowed[] = {"numpy.core.multiarray._reconstruct",
                                    "numpy._core.multiarray._reconstruct",
                                    "numpy.ndarray",
                                    "numpy.dtype",
                                    "numpy.core.multiarray.scalar",
                                    "numpy._core.multiarray.scalar"};
    for (const char* a : allowed)
      if (full == a) {
        auto g = make(Kind::global);
        g->text = full;
        return g;
      }
    fail("pickle references " + full +
         ", which semsuper does not load (only dicts, lists, "
         "tuples, numbers, strings and numpy arrays)");
  }

  PyPtr reduce(const PyPtr& callable, const PyPtr& args) {
    if (callable->kind != Kind::global || args->kind != Kind::tuple)
      fail("malformed pickle (REDUCE of a " + std::string(callable->kind_name()) + ")");
    const std::string& f = callable->text;
    if (f.ends_with("._reconstruct")) {  // _reconstruct(ndarray, (0,), b'b'): an empty array
      auto a = make(Kind::ndarray);
      return a;
    }
    if (f == "numpy.dtype") {  // dtype('f8', False, True)
      if (args->items.empty() || args->items[0]->kind != Kind::str) fail("malformed numpy dtype");
      auto d = make(Kind::dtype);
      d->text = args->items[0]->text;  // e.g. "f8", "O8"; byte order comes with BUILD
      return d;
    }
    if (f.ends_with(".scalar")) {  // numpy scalar: scalar(dtype, bytes)
      if (args->items.size() != 2 || args->items[0]->kind != Kind::dtype ||
          args->items[1]->kind != Kind::bytes)
        fail("malformed numpy scalar");
      const auto& raw = args->items[1]->text;
      const NdArray a = to_array(args->items[0], {}, false, raw);
      auto v = make(Kind::real);
      v->real = a.to_doubles().at(0);
      return v;
    }
    fail("cannot call " + f);
  }

  NdArray to_array(const PyPtr& dtype, std::vector<std::size_t> shape, bool fortran,
                   const std::string& raw) {
    // The dtype name carries kind and size ("f8"); BUILD gave the byte order ('<', '>', '|').
    std::string descr = dtype->text;
    const char order = static_cast<char>(dtype->integer);
    if (descr.size() >= 2 && std::isalpha(static_cast<unsigned char>(descr[0])) &&
        std::isdigit(static_cast<unsigned char>(descr[1])))
      descr = std::string(1, order == '>' ? '>' : '<') + descr;
    try {
      return make_ndarray(descr, std::move(shape), fortran,
                          std::as_bytes(std::span<const char>(raw.data(), raw.size())));
    } catch (const std::runtime_error& e) {
      fail(e.what());
    }
  }

  void build(const PyPtr& obj, const PyPtr& state) {
    if (obj->kind == Kind::dtype) {  // (3, '<', None, None, None, -1, -1, flags)
      if (state->kind == Kind::tuple && state->items.size() >= 2 &&
          state->items[1]->kind == Kind::str && state->items[1]->text.size() == 1)
        obj->integer = state->items[1]->text[0];
      return;
    }
    if (obj->kind != Kind::ndarray)
      fail("malformed pickle (BUILD on a " + std::string(obj->kind_name()) + ")");
    // (version, shape, dtype, is_fortran, data): data is bytes, or a list for object arrays.
    if (state->kind != Kind::tuple || state->items.size() != 5) fail("malformed numpy array state");
    const auto& shape_v = state->items[1];
    const auto& dtype = state->items[2];
    const auto& fortran = state->items[3];
    const auto& data = state->items[4];
    if (shape_v->kind != Kind::tuple || dtype->kind != Kind::dtype)
      fail("malformed numpy array state");
    std::vector<std::size_t> shape;
    for (const auto& d : shape_v->items) {
      if (d->kind != Kind::integer || d->integer < 0) fail("malformed numpy array shape");
      shape.push_back(static_cast<std::size_t>(d->integer));
    }
    const bool is_fortran = fortran->integer != 0;
    if (dtype->text == "O8" || dtype->text == "O4" || dtype->text == "O") {
      if (data->kind != Kind::list) fail("malformed object array");
      obj->objects = data->items;
      obj->object_shape = shape;
      contain(obj, obj->objects);
      std::size_t n = 1;
      for (auto s : shape) n *= s;
      if (n != obj->objects.size()) fail("object array has the wrong number of elements");
      return;
    }
    if (data->kind != Kind::bytes)
      fail("numpy array data is a " + std::string(data->kind_name()) + ", expected bytes");
    obj->array = to_array(dtype, std::move(shape), is_fortran, data->text);
  }

  std::span<const std::byte> b_;
  const std::filesystem::path& source_;
  std::size_t pos_ = 0;
  std::vector<PyPtr> stack_;
  std::vector<PyPtr> memo_;
};

}  // namespace

PyPtr unpickle(std::span<const std::byte> bytes, const std::filesystem::path& source) {
  return Unpickler(bytes, source).run();
}

}  // namespace semsuper::io
