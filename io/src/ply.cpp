#include "semsuper/io/ply.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <sstream>
#include <string>

#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"
#include "semsuper/io/json.h"

namespace semsuper::io {

namespace {

enum class PType { f32, f64, u8, i8, u16, i16, u32, i32 };

struct Property {
  std::string name;
  PType type;
};

std::size_t ptype_size(PType t) {
  switch (t) {
    case PType::u8:
    case PType::i8:
      return 1;
    case PType::u16:
    case PType::i16:
      return 2;
    case PType::f32:
    case PType::u32:
    case PType::i32:
      return 4;
    case PType::f64:
      return 8;
  }
  return 0;
}

bool parse_ptype(const std::string& s, PType& t) {
  if (s == "float" || s == "float32")
    t = PType::f32;
  else if (s == "double" || s == "float64")
    t = PType::f64;
  else if (s == "uchar" || s == "uint8")
    t = PType::u8;
  else if (s == "char" || s == "int8")
    t = PType::i8;
  else if (s == "ushort" || s == "uint16")
    t = PType::u16;
  else if (s == "short" || s == "int16")
    t = PType::i16;
  else if (s == "uint" || s == "uint32")
    t = PType::u32;
  else if (s == "int" || s == "int32")
    t = PType::i32;
  else
    return false;
  return true;
}

double decode(PType t, const char* p) {
  switch (t) {
    case PType::f32: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case PType::f64: {
      double v;
      std::memcpy(&v, p, 8);
      return v;
    }
    case PType::u8:
      return static_cast<unsigned char>(*p);
    case PType::i8:
      return static_cast<signed char>(*p);
    case PType::u16: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case PType::i16: {
      std::int16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case PType::u32: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case PType::i32: {
      std::int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
  return 0;
}

std::uint8_t to_u8(double v) {
  return std::isfinite(v) ? static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0)) : 0;
}

}  // namespace

void write_ply(const std::filesystem::path& file, const PointCloud& c, PlyFormat format) {
  const std::size_t n = c.size();
  auto check = [&](std::size_t size, std::size_t per, const char* what) {
    if (size != 0 && size != n * per)
      throw IoError(file, std::string(what) + " has " + std::to_string(size) + " values for " +
                              std::to_string(n) + " points");
  };
  check(c.normals.size(), 1, "normals");
  check(c.colors.size(), 1, "colors");
  check(c.radius.size(), 1, "radius");
  check(c.confidence.size(), 1, "confidence");
  check(c.label.size(), 1, "label");
  check(c.scores.size(), c.score_count, "scores");

  std::ostringstream h;
  h << "ply\nformat " << (format == PlyFormat::binary ? "binary_little_endian" : "ascii")
    << " 1.0\n";
  h << "comment written by semsuper\nelement vertex " << n << "\n";
  h << "property float x\nproperty float y\nproperty float z\n";
  if (!c.normals.empty()) h << "property float nx\nproperty float ny\nproperty float nz\n";
  if (!c.colors.empty()) h << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (!c.radius.empty()) h << "property float radius\n";
  if (!c.confidence.empty()) h << "property float confidence\n";
  if (!c.label.empty()) h << "property uchar label\n";
  if (!c.scores.empty())
    for (std::uint32_t k = 0; k < c.score_count; ++k) h << "property float score_" << k << "\n";
  h << "end_header\n";
  std::string out = h.str();

  if (format == PlyFormat::binary) {
    static_assert(std::endian::native == std::endian::little,
                  "binary PLY writer assumes little endian");
    auto put = [&](const void* p, std::size_t bytes) {
      out.append(static_cast<const char*>(p), bytes);
    };
    for (std::size_t i = 0; i < n; ++i) {
      put(c.positions[i].data(), 12);
      if (!c.normals.empty()) put(c.normals[i].data(), 12);
      if (!c.colors.empty()) put(c.colors[i].data(), 3);
      if (!c.radius.empty()) put(&c.radius[i], 4);
      if (!c.confidence.empty()) put(&c.confidence[i], 4);
      if (!c.label.empty()) put(&c.label[i], 1);
      if (!c.scores.empty()) put(&c.scores[i * c.score_count], 4 * c.score_count);
    }
  } else {
    std::ostringstream s;
    s.precision(9);
    for (std::size_t i = 0; i < n; ++i) {
      s << c.positions[i][0] << ' ' << c.positions[i][1] << ' ' << c.positions[i][2];
      if (!c.normals.empty())
        s << ' ' << c.normals[i][0] << ' ' << c.normals[i][1] << ' ' << c.normals[i][2];
      if (!c.colors.empty())
        s << ' ' << int(c.colors[i][0]) << ' ' << int(c.colors[i][1]) << ' ' << int(c.colors[i][2]);
      if (!c.radius.empty()) s << ' ' << c.radius[i];
      if (!c.confidence.empty()) s << ' ' << c.confidence[i];
      if (!c.label.empty()) s << ' ' << int(c.label[i]);
      for (std::uint32_t k = 0; k < (c.scores.empty() ? 0 : c.score_count); ++k)
        s << ' ' << c.scores[i * c.score_count + k];
      s << '\n';
    }
    out += s.str();
  }
  write_text_file(file, out);
}

PointCloud read_ply(const std::filesystem::path& file) {
  const std::string data = read_file(file);
  auto fail = [&](const std::string& why) { throw IoError(file, why); };
  const auto header_end = data.find("end_header");
  if (data.rfind("ply", 0) != 0 || header_end == std::string::npos)
    fail("not a PLY file (no 'ply' ... 'end_header')");
  std::size_t body = data.find('\n', header_end);
  if (body == std::string::npos) fail("truncated header");
  ++body;

  std::istringstream h(data.substr(0, header_end));
  std::string line;
  bool binary = false, in_vertex = false, have_format = false;
  std::size_t count = 0;
  std::vector<Property> props;
  int element_index = -1;
  while (std::getline(h, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    if (word == "format") {
      std::string f;
      ls >> f;
      if (f == "binary_little_endian")
        binary = true;
      else if (f == "ascii")
        binary = false;
      else
        fail("unsupported PLY format '" + f + "' (binary_little_endian or ascii)");
      have_format = true;
    } else if (word == "element") {
      std::string name;
      long long n = -1;
      ls >> name >> n;
      ++element_index;
      in_vertex = name == "vertex";
      if (in_vertex) {
        if (element_index != 0) fail("the vertex element must come first");
        if (n < 0 || n > 500'000'000) fail("bad vertex count");
        count = static_cast<std::size_t>(n);
      }
    } else if (word == "property" && in_vertex) {
      std::string type, name;
      ls >> type;
      if (type == "list") fail("list properties in the vertex element are not supported");
      ls >> name;
      Property p{name, PType::f32};
      if (!parse_ptype(type, p.type)) fail("unknown property type '" + type + "'");
      props.push_back(p);
    }
  }
  if (!have_format) fail("header has no format line");
  auto index_of = [&](const std::string& name) -> int {
    for (std::size_t i = 0; i < props.size(); ++i)
      if (props[i].name == name) return static_cast<int>(i);
    return -1;
  };
  const int ix = index_of("x"), iy = index_of("y"), iz = index_of("z");
  if (ix < 0 || iy < 0 || iz < 0) fail("vertices have no x, y, z");

  std::size_t stride = 0;
  for (const auto& p : props) stride += ptype_size(p.type);
  std::vector<double> row(props.size());
  std::istringstream ascii(binary ? std::string() : data.substr(body));
  if (binary && (data.size() - body) / stride < count)
    fail("truncated: " + std::to_string(count) + " vertices declared, data for " +
         std::to_string((data.size() - body) / stride));

  PointCloud c;
  const int in_ = index_of("nx"), ir = index_of("red"), irad = index_of("radius"),
            iconf = index_of("confidence"), ilab = index_of("label");
  std::vector<int> score_idx;
  for (int k = 0; index_of("score_" + std::to_string(k)) >= 0; ++k)
    score_idx.push_back(index_of("score_" + std::to_string(k)));
  c.score_count = static_cast<std::uint32_t>(score_idx.size());
  for (std::size_t i = 0; i < count; ++i) {
    if (binary) {
      const char* p = data.data() + body + i * stride;
      for (std::size_t k = 0; k < props.size(); ++k) {
        row[k] = decode(props[k].type, p);
        p += ptype_size(props[k].type);
      }
    } else {
      for (std::size_t k = 0; k < props.size(); ++k)
        if (!(ascii >> row[k])) fail("truncated or malformed at vertex " + std::to_string(i));
    }
    auto f = [&](int k) { return static_cast<float>(row[static_cast<std::size_t>(k)]); };
    c.positions.push_back({f(ix), f(iy), f(iz)});
    if (in_ >= 0)
      c.normals.push_back({f(in_), f(index_of("ny") >= 0 ? index_of("ny") : in_),
                           f(index_of("nz") >= 0 ? index_of("nz") : in_)});
    if (ir >= 0) {
      const int ig = index_of("green"), ib = index_of("blue");
      if (ig < 0 || ib < 0) fail("colour needs red, green and blue");
      c.colors.push_back({to_u8(row[ir]), to_u8(row[ig]), to_u8(row[ib])});
    }
    if (irad >= 0) c.radius.push_back(f(irad));
    if (iconf >= 0) c.confidence.push_back(f(iconf));
    if (ilab >= 0) c.label.push_back(to_u8(row[ilab]));
    for (int k : score_idx) c.scores.push_back(f(k));
  }
  return c;
}

}  // namespace semsuper::io
