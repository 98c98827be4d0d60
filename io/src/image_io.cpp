#include "semsuper/io/image_io.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "semsuper/io/error.h"

namespace semsuper::io {

namespace {

// OpenImageIO's errors stack the decoder's lines ("Read error: ...\nPNG read error: ...\nPNG
// library error"): every error is one line, so they are joined, repeats dropped.
std::string one_line(const std::string& text) {
  std::string out, line;
  std::vector<std::string> seen;
  for (std::size_t a = 0; a <= text.size();) {
    const std::size_t b = std::min(text.find('\n', a), text.size());
    line = text.substr(a, b - a);
    a = b + 1;
    if (line.empty() || std::find(seen.begin(), seen.end(), line) != seen.end()) continue;
    seen.push_back(line);
    out += (out.empty() ? "" : "; ") + line;
  }
  return out;
}

std::string lower_extension(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// A sibling name that keeps the extension (OpenImageIO picks the format from it).
std::filesystem::path temporary_name(const std::filesystem::path& file) {
  auto tmp = file;
  tmp.replace_filename("." + file.stem().string() + ".partial" + file.extension().string());
  return tmp;
}

void commit(const std::filesystem::path& tmp, const std::filesystem::path& file) {
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw IoError(file, "cannot rename the finished temporary file into place: " + ec.message());
  }
}

void create_parent(const std::filesystem::path& file) {
  if (file.parent_path().empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(file.parent_path(), ec);
  if (ec) throw IoError(file.parent_path(), "cannot create the folder: " + ec.message());
}

// `bytes` under the temporary name, every write(2) and close(2) checked (a full disk fails one
// of them with ENOSPC, a failing one with EIO), then renamed into place: the file appears whole
// or not at all, and a failed write leaves nothing under either name.
void write_bytes_atomically(const std::filesystem::path& file, const void* data, std::size_t size) {
  create_parent(file);
  const auto tmp = temporary_name(file);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) throw IoError(file, std::string("cannot open for writing: ") + std::strerror(errno));
  const auto* p = static_cast<const char*>(data);
  int error = 0;
  for (std::size_t done = 0; done < size && !error;) {
    const ssize_t n = ::write(fd, p + done, size - done);
    if (n > 0)
      done += static_cast<std::size_t>(n);
    else if (n < 0 && errno != EINTR)
      error = errno;
    else if (n == 0)
      error = EIO;
  }
  if (::close(fd) != 0 && !error) error = errno;
  if (error) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw IoError(file, std::string("write failed: ") + std::strerror(error));
  }
  commit(tmp, file);
}

// Why a writer that reports no errno may have failed: the file system's free space.
std::string space_note(const std::filesystem::path& file) {
  struct statvfs s {};
  const auto dir = file.parent_path().empty() ? std::filesystem::path(".") : file.parent_path();
  if (::statvfs(dir.c_str(), &s) == 0 && s.f_bavail * s.f_frsize < 64 * 1024)
    return std::string(std::strerror(ENOSPC));
  return "the writer reported no reason";
}

template <class T>
std::vector<T> quantise(const std::vector<float>& pixels, float scale) {
  std::vector<T> out(pixels.size());
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    const float v = std::isfinite(pixels[i]) ? std::clamp(pixels[i], 0.0f, 1.0f) : 0.0f;
    out[i] = static_cast<T>(std::lround(v * scale));
  }
  return out;
}

// Portable float map (Middlebury's disparity format): "Pf" (grey) or "PF" (RGB), rows from the
// bottom, little-endian (negative scale). OpenImageIO here reads PFM but does not write it.
std::string pfm_bytes(const std::filesystem::path& file, const ImageF& image) {
  if (image.channels != 1 && image.channels != 3)
    throw IoError(file,
                  "PFM holds 1 or 3 channels, the image has " + std::to_string(image.channels));
  std::string out = std::string(image.channels == 1 ? "Pf" : "PF") + "\n" +
                    std::to_string(image.width) + " " + std::to_string(image.height) + "\n-1\n";
  const std::size_t row = std::size_t{image.width} * image.channels;
  for (std::size_t y = image.height; y-- > 0;)
    for (std::size_t i = 0; i < row; ++i) {
      const float v = image.pixels[y * row + i];
      std::uint32_t bits;
      std::memcpy(&bits, &v, sizeof bits);
      for (int b = 0; b < 4; ++b) out.push_back(static_cast<char>((bits >> (8 * b)) & 0xffu));
    }
  return out;
}

}  // namespace

void write_image(const std::filesystem::path& file, const ImageF& image, PixelType type,
                 int png_compression) {
  if (image.width == 0 || image.height == 0 || image.channels == 0 ||
      image.pixels.size() != std::size_t{image.width} * image.height * image.channels)
    throw IoError(file, "image to write is empty or its pixel count does not match its size");
  const std::string ext = lower_extension(file);
  if (type == PixelType::automatic)
    type = (ext == ".exr" || ext == ".pfm" || ext == ".hdr" || ext == ".tif" || ext == ".tiff")
               ? PixelType::f32
               : PixelType::u8;
  if (ext == ".pfm") {
    if (type != PixelType::f32) throw IoError(file, "PFM files hold floats only");
    write_text_file(file, pfm_bytes(file, image));
    return;
  }
  create_parent(file);
  const auto tmp = temporary_name(file);
  // Encoded in memory and written by write_bytes_atomically where the format allows: the PNG
  // writer does not report a failed write (a full disk left 0-byte files under final names).
  // (Declared before the writer, which must not outlive them.)
  std::vector<unsigned char> encoded;
  OIIO::Filesystem::IOVecOutput memory(encoded);
  auto out = OIIO::ImageOutput::create(tmp.string());
  if (!out)
    throw IoError(file, "no image writer for '" + ext + "' (" + one_line(OIIO::geterror()) + ")");

  const OIIO::TypeDesc td = type == PixelType::u8    ? OIIO::TypeDesc::UINT8
                            : type == PixelType::u16 ? OIIO::TypeDesc::UINT16
                                                     : OIIO::TypeDesc::FLOAT;
  OIIO::ImageSpec spec(static_cast<int>(image.width), static_cast<int>(image.height),
                       static_cast<int>(image.channels), td);
  if (ext == ".png") spec.attribute("png:compressionLevel", std::clamp(png_compression, 0, 9));
  const bool in_memory = out->supports("ioproxy") && out->set_ioproxy(&memory);
  if (!out->open(tmp.string(), spec))
    throw IoError(file, "cannot open for writing: " + one_line(out->geterror()));
  bool ok = false;
  if (type == PixelType::u8) {
    const auto q = quantise<std::uint8_t>(image.pixels, 255.0f);
    ok = out->write_image(OIIO::TypeDesc::UINT8, q.data());
  } else if (type == PixelType::u16) {
    const auto q = quantise<std::uint16_t>(image.pixels, 65535.0f);
    ok = out->write_image(OIIO::TypeDesc::UINT16, q.data());
  } else {
    ok = out->write_image(OIIO::TypeDesc::FLOAT, image.pixels.data());
  }
  std::string error = ok ? std::string() : one_line(out->geterror());
  ok = out->close() && ok;
  if (ok && in_memory) {
    if (encoded.empty()) throw IoError(file, "write failed: the encoder produced no bytes");
    write_bytes_atomically(file, encoded.data(), encoded.size());
    return;
  }
  // Written by the library itself: an empty file is a failed write whatever it said.
  std::error_code ec;
  if (ok && !(std::filesystem::file_size(tmp, ec) > 0 && !ec)) {
    ok = false;
    error = space_note(tmp);
  }
  if (!ok) {
    std::filesystem::remove(tmp, ec);
    throw IoError(file, "write failed: " + (error.empty() ? space_note(tmp) : error));
  }
  commit(tmp, file);
}

namespace {
// An image file opened for reading, with pixels (both readers' first checks).
auto open_image(const std::filesystem::path& file) {
  if (!std::filesystem::exists(file)) throw IoError(file, "no such file");
  auto in = OIIO::ImageInput::open(file.string());
  if (!in) throw IoError(file, "not a readable image (" + one_line(OIIO::geterror()) + ")");
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0)
    throw IoError(file, "image has no pixels");
  return in;
}
}  // namespace

ImageF read_image(const std::filesystem::path& file) {
  const auto in = open_image(file);
  const OIIO::ImageSpec& spec = in->spec();
  ImageF image;
  image.width = static_cast<std::uint32_t>(spec.width);
  image.height = static_cast<std::uint32_t>(spec.height);
  image.channels = static_cast<std::uint32_t>(spec.nchannels);
  image.pixels.resize(std::size_t{image.width} * image.height * image.channels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, image.pixels.data()))
    throw IoError(file, "cannot decode: " + one_line(in->geterror()));
  in->close();
  return image;
}

ImageU16 read_integer_image(const std::filesystem::path& file) {
  const auto in = open_image(file);
  const OIIO::ImageSpec& spec = in->spec();
  const OIIO::TypeDesc format = spec.format;
  if (format != OIIO::TypeDesc::UINT8 && format != OIIO::TypeDesc::UINT16)
    throw IoError(file, std::string("holds ") + format.c_str() +
                            " samples; class ids are 8- or 16-bit unsigned integers");
  ImageU16 image;
  image.width = static_cast<std::uint32_t>(spec.width);
  image.height = static_cast<std::uint32_t>(spec.height);
  image.channels = static_cast<std::uint32_t>(spec.nchannels);
  image.bits = format == OIIO::TypeDesc::UINT8 ? 8 : 16;
  const std::size_t count = std::size_t{image.width} * image.height * image.channels;
  // Read in the file's own type: OpenImageIO converts between integer types by rescaling.
  bool ok = false;
  if (image.bits == 8) {
    std::vector<std::uint8_t> bytes(count);
    ok = in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, bytes.data());
    image.pixels.assign(bytes.begin(), bytes.end());
  } else {
    image.pixels.resize(count);
    ok = in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT16, image.pixels.data());
  }
  if (!ok) throw IoError(file, "cannot decode: " + one_line(in->geterror()));
  in->close();
  return image;
}

void write_text_file(const std::filesystem::path& file, std::string_view text) {
  write_bytes_atomically(file, text.data(), text.size());
}

}  // namespace semsuper::io
