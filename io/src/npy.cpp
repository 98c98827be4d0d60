#include "semsuper/io/npy.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"
#include "semsuper/io/json.h"

namespace semsuper::io {

std::size_t dtype_size(DType t) {
  switch (t) {
    case DType::b1:
    case DType::i1:
    case DType::u1:
      return 1;
    case DType::i2:
    case DType::u2:
    case DType::f2:
      return 2;
    case DType::i4:
    case DType::u4:
    case DType::f4:
      return 4;
    case DType::i8:
    case DType::u8:
    case DType::f8:
      return 8;
  }
  return 0;
}

const char* dtype_name(DType t) {
  switch (t) {
    case DType::b1:
      return "bool";
    case DType::i1:
      return "int8";
    case DType::u1:
      return "uint8";
    case DType::i2:
      return "int16";
    case DType::u2:
      return "uint16";
    case DType::i4:
      return "int32";
    case DType::u4:
      return "uint32";
    case DType::i8:
      return "int64";
    case DType::u8:
      return "uint64";
    case DType::f2:
      return "float16";
    case DType::f4:
      return "float32";
    case DType::f8:
      return "float64";
  }
  return "?";
}

std::size_t NdArray::size() const {
  std::size_t n = 1;
  for (auto s : shape) n *= s;
  return n;
}

std::string NdArray::shape_string() const {
  std::string s = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  if (shape.size() == 1) s += ",";
  return s + ")";
}

namespace {

float half_to_float(std::uint16_t h) {
  const std::uint32_t sign = (h & 0x8000u) << 16;
  const std::uint32_t exp = (h >> 10) & 0x1F;
  const std::uint32_t mant = h & 0x3FF;
  if (exp == 0) {  // zero / subnormal
    const float v = std::ldexp(static_cast<float>(mant), -24);
    return sign ? -v : v;
  }
  std::uint32_t bits;
  if (exp == 31)
    bits = sign | 0x7F800000u | (mant << 13);  // inf / nan
  else
    bits = sign | ((exp + 112) << 23) | (mant << 13);
  return std::bit_cast<float>(bits);
}

template <class T>
double load(const std::byte* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return static_cast<double>(v);
}

double element(DType t, const std::byte* p) {
  switch (t) {
    case DType::b1:
      return std::to_integer<int>(*p) != 0 ? 1.0 : 0.0;
    case DType::i1:
      return load<std::int8_t>(p);
    case DType::u1:
      return load<std::uint8_t>(p);
    case DType::i2:
      return load<std::int16_t>(p);
    case DType::u2:
      return load<std::uint16_t>(p);
    case DType::i4:
      return load<std::int32_t>(p);
    case DType::u4:
      return load<std::uint32_t>(p);
    case DType::i8:
      return load<std::int64_t>(p);
    case DType::u8:
      return load<std::uint64_t>(p);
    case DType::f2: {
      std::uint16_t h;
      std::memcpy(&h, p, 2);
      return half_to_float(h);
    }
    case DType::f4:
      return load<float>(p);
    case DType::f8:
      return load<double>(p);
  }
  return 0.0;
}

// Parses "<f4", "|u1", ">i8", "float32", "bool" ... into type and "needs byte swap".
std::pair<DType, bool> parse_descr(std::string_view descr) {
  static const std::pair<std::string_view, DType> names[] = {
      {"bool", DType::b1},    {"int8", DType::i1},    {"uint8", DType::u1},
      {"int16", DType::i2},   {"uint16", DType::u2},  {"int32", DType::i4},
      {"uint32", DType::u4},  {"int64", DType::i8},   {"uint64", DType::u8},
      {"float16", DType::f2}, {"float32", DType::f4}, {"float64", DType::f8}};
  for (const auto& [n, t] : names)
    if (descr == n) return {t, false};
  std::string_view code = descr;
  bool big = false;
  if (!code.empty() && (code[0] == '<' || code[0] == '>' || code[0] == '|' || code[0] == '=')) {
    big = code[0] == '>';
    code.remove_prefix(1);
  }
  static const std::pair<std::string_view, DType> codes[] = {
      {"b1", DType::b1}, {"?", DType::b1},  {"i1", DType::i1}, {"u1", DType::u1}, {"i2", DType::i2},
      {"u2", DType::u2}, {"i4", DType::i4}, {"u4", DType::u4}, {"i8", DType::i8}, {"u8", DType::u8},
      {"f2", DType::f2}, {"f4", DType::f4}, {"f8", DType::f8}};
  for (const auto& [c, t] : codes)
    if (code == c)
      return {t, big != (std::endian::native == std::endian::big) && dtype_size(t) > 1};
  throw std::runtime_error("unsupported dtype '" + std::string(descr) +
                           "' (supported: bool, (u)int8-64, float16/32/64)");
}

}  // namespace

NdArray make_ndarray(std::string_view descr, std::vector<std::size_t> shape, bool fortran_order,
                     std::span<const std::byte> raw) {
  const auto [dtype, swap] = parse_descr(descr);
  NdArray a;
  a.dtype = dtype;
  a.shape = std::move(shape);
  const std::size_t es = dtype_size(dtype);
  std::size_t n = 1;
  for (auto s : a.shape) {
    if (s != 0 && n > std::numeric_limits<std::size_t>::max() / 16 / s)
      throw std::runtime_error("array shape " + a.shape_string() + " is too large");
    n *= s;
  }
  if (raw.size() != n * es)
    throw std::runtime_error("array data has " + std::to_string(raw.size()) + " bytes, shape " +
                             a.shape_string() + " of " + dtype_name(dtype) + " needs " +
                             std::to_string(n * es) + " (truncated file?)");
  a.data.assign(raw.begin(), raw.end());
  if (swap)
    for (std::size_t i = 0; i < n; ++i)
      std::reverse(a.data.begin() + i * es, a.data.begin() + (i + 1) * es);
  if (fortran_order && a.shape.size() > 1 && n > 0) {
    // Fortran order: the first index varies fastest. Reorder into C order.
    std::vector<std::byte> c(a.data.size());
    const std::size_t dims = a.shape.size();
    std::vector<std::size_t> index(dims, 0);
    for (std::size_t f = 0; f < n; ++f) {
      std::size_t ci = 0;
      for (std::size_t d = 0; d < dims; ++d) ci = ci * a.shape[d] + index[d];
      std::memcpy(c.data() + ci * es, a.data.data() + f * es, es);
      for (std::size_t d = 0; d < dims; ++d) {  // advance the Fortran-order counter
        if (++index[d] < a.shape[d]) break;
        index[d] = 0;
      }
    }
    a.data = std::move(c);
  }
  return a;
}

std::vector<double> NdArray::to_doubles() const {
  std::vector<double> out(size());
  const std::size_t es = dtype_size(dtype);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = element(dtype, data.data() + i * es);
  return out;
}

std::vector<float> NdArray::to_floats() const {
  std::vector<float> out(size());
  const std::size_t es = dtype_size(dtype);
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = static_cast<float>(element(dtype, data.data() + i * es));
  return out;
}

namespace {

struct Header {
  std::string descr;
  bool fortran_order = false;
  std::vector<std::size_t> shape;
  std::size_t data_offset = 0;
};

// The header is a Python dict literal: {'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }
Header parse_header(std::span<const std::byte> bytes, const std::filesystem::path& source) {
  auto fail = [&](const std::string& why) -> void {
    throw IoError(source, "not a valid .npy file: " + why);
  };
  static constexpr unsigned char magic[] = {0x93, 'N', 'U', 'M', 'P', 'Y'};
  if (bytes.size() < 10 || std::memcmp(bytes.data(), magic, 6) != 0)
    fail("missing \\x93NUMPY magic");
  const int major = std::to_integer<int>(bytes[6]);
  std::size_t header_len = 0, start = 0;
  if (major == 1) {
    header_len =
        std::to_integer<std::size_t>(bytes[8]) | (std::to_integer<std::size_t>(bytes[9]) << 8);
    start = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) fail("truncated header");
    header_len = 0;
    for (int i = 0; i < 4; ++i) header_len |= std::to_integer<std::size_t>(bytes[8 + i]) << (8 * i);
    start = 12;
  } else {
    fail("format version " + std::to_string(major) + " (supported: 1, 2, 3)");
  }
  if (start + header_len > bytes.size()) fail("header longer than the file (truncated?)");
  const std::string text(reinterpret_cast<const char*>(bytes.data() + start), header_len);

  Header h;
  h.data_offset = start + header_len;
  auto value_after = [&](const std::string& key) -> std::size_t {
    const auto k = text.find("'" + key + "'");
    if (k == std::string::npos) fail("header lacks '" + key + "'");
    const auto colon = text.find(':', k);
    if (colon == std::string::npos) fail("header is malformed near '" + key + "'");
    std::size_t p = colon + 1;
    while (p < text.size() && text[p] == ' ') ++p;
    return p;
  };
  std::size_t p = value_after("descr");
  if (p >= text.size()) fail("header is malformed near 'descr'");
  if (text[p] == '[') fail("structured dtypes are not supported");
  if (text[p] != '\'') fail("header is malformed near 'descr'");
  const auto end = text.find('\'', p + 1);
  if (end == std::string::npos) fail("header is malformed near 'descr'");
  h.descr = text.substr(p + 1, end - p - 1);

  p = value_after("fortran_order");
  if (text.compare(p, 4, "True") == 0)
    h.fortran_order = true;
  else if (text.compare(p, 5, "False") == 0)
    h.fortran_order = false;
  else
    fail("'fortran_order' is neither True nor False");

  p = value_after("shape");
  if (p >= text.size() || text[p] != '(') fail("'shape' is not a tuple");
  const auto close = text.find(')', p);
  if (close == std::string::npos) fail("'shape' tuple is not closed");
  std::string dims = text.substr(p + 1, close - p - 1);
  std::size_t i = 0;
  while (i < dims.size()) {
    while (i < dims.size() && (dims[i] == ' ' || dims[i] == ',')) ++i;
    if (i >= dims.size()) break;
    std::size_t v = 0, digits = 0;
    while (i < dims.size() && dims[i] >= '0' && dims[i] <= '9') {
      if (v > (std::size_t{1} << 40)) fail("'shape' has an absurd dimension");
      v = v * 10 + static_cast<std::size_t>(dims[i] - '0');
      ++i;
      ++digits;
    }
    if (digits == 0) fail("'shape' holds something other than non-negative integers");
    h.shape.push_back(v);
  }
  return h;
}

}  // namespace

NdArray parse_npy(std::span<const std::byte> bytes, const std::filesystem::path& source) {
  const Header h = parse_header(bytes, source);
  if (h.descr == "|O" || h.descr == "O")
    throw IoError(source, "holds pickled Python objects, not a numeric array");
  try {
    return make_ndarray(h.descr, h.shape, h.fortran_order, bytes.subspan(h.data_offset));
  } catch (const std::runtime_error& e) {
    throw IoError(source, e.what());
  }
}

NdArray read_npy(const std::filesystem::path& file) {
  const std::string data = read_file(file);
  return parse_npy(std::as_bytes(std::span<const char>(data)), file);
}

PyPtr parse_npy_pickle(std::span<const std::byte> bytes, const std::filesystem::path& source) {
  const Header h = parse_header(bytes, source);
  if (h.descr != "|O" && h.descr != "O")
    throw IoError(source, "holds a numeric array (" + h.descr + "), not pickled objects");
  PyPtr v = unpickle(bytes.subspan(h.data_offset), source);
  // np.save of a non-array object stores a 0-d object array holding it.
  if (v->kind == PyValue::Kind::ndarray && v->object_shape.empty() && v->objects.size() == 1)
    return v->objects[0];
  return v;
}

PyPtr read_npy_pickle(const std::filesystem::path& file) {
  const std::string data = read_file(file);
  return parse_npy_pickle(std::as_bytes(std::span<const char>(data)), file);
}

void write_npy(const std::filesystem::path& file, const NdArray& array) {
  std::string descr;
  switch (array.dtype) {
    case DType::b1:
      descr = "|b1";
      break;
    case DType::i1:
      descr = "|i1";
      break;
    case DType::u1:
      descr = "|u1";
      break;
    default:
      descr =
          std::string(std::endian::native == std::endian::little ? "<" : ">") +
          (array.dtype == DType::f2 || array.dtype == DType::f4 || array.dtype == DType::f8 ? "f"
           : (array.dtype == DType::u2 || array.dtype == DType::u4 || array.dtype == DType::u8)
               ? "u"
               : "i") +
          std::to_string(dtype_size(array.dtype));
  }
  std::string header =
      "{'descr': '" + descr + "', 'fortran_order': False, 'shape': " + array.shape_string() + ", }";
  const std::size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header += '\n';
  std::string out("\x93NUMPY\x01\x00", 8);
  out += static_cast<char>(header.size() & 0xFF);
  out += static_cast<char>(header.size() >> 8);
  out += header;
  out.append(reinterpret_cast<const char*>(array.data.data()), array.data.size());
  write_text_file(file, out);
}

NdArray make_float_array(std::vector<std::size_t> shape, std::span<const float> values) {
  NdArray a;
  a.dtype = DType::f4;
  a.shape = std::move(shape);
  if (a.size() != values.size())
    throw std::invalid_argument("make_float_array: " + std::to_string(values.size()) +
                                " values for shape " + a.shape_string());
  const auto bytes = std::as_bytes(values);
  a.data.assign(bytes.begin(), bytes.end());
  return a;
}

}  // namespace semsuper::io
