// Image files through OpenImageIO: PNG (8/16-bit), EXR (float), TIFF, JPEG, ...
#pragma once
#include <cstdint>
#include <filesystem>
#include <string_view>
#include <vector>

namespace semsuper::io {

/// A row-major image with interleaved channels, as floats. Integer files are read normalised
/// to [0, 1] (8-bit 255 -> 1.0); float files are read as stored.
struct ImageF {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::uint32_t channels = 0;
  std::vector<float> pixels;  ///< width * height * channels

  float& at(std::uint32_t x, std::uint32_t y, std::uint32_t c = 0) {
    return pixels[(std::size_t{y} * width + x) * channels + c];
  }
  float at(std::uint32_t x, std::uint32_t y, std::uint32_t c = 0) const {
    return pixels[(std::size_t{y} * width + x) * channels + c];
  }
};

/// Storage type of a written file. `automatic`: float for .exr/.pfm/.hdr/.tif(f), 8-bit otherwise.
enum class PixelType { automatic, u8, u16, f32 };

/// Writes `image`; integer types clamp to [0, 1] and scale. Atomic: the file appears complete or
/// not at all (encoded in memory, then written as write_text_file writes). Throws IoError naming
/// the file and the reason (a full disk: "write failed: No space left on device").
/// `png_compression`: zlib level 0-9 for PNG (OpenImageIO's default 6; image sequences use 2,
/// about twice as fast for files a few percent larger).
void write_image(const std::filesystem::path& file, const ImageF& image,
                 PixelType type = PixelType::automatic, int png_compression = 6);

/// Reads any format OpenImageIO knows. Throws IoError naming the file and the reason.
ImageF read_image(const std::filesystem::path& file);

/// An integer image's samples as the file stores them: 8-bit 7 is 7, 16-bit 257 is 257 (never
/// rescaled, never guessed from the values). For class-id images.
struct ImageU16 {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::uint32_t channels = 0;
  std::uint32_t bits = 0;             ///< bits per sample of the file: 8 or 16
  std::vector<std::uint16_t> pixels;  ///< width * height * channels
};
/// Reads an 8- or 16-bit integer image (PNG, PGM, TIFF, ...). Throws IoError naming the file and
/// the reason, also for a float or a 32-bit file.
ImageU16 read_integer_image(const std::filesystem::path& file);

/// Writes text atomically: under a temporary name in the same folder (".<stem>.partial<ext>"),
/// every write(2) and close(2) checked, then renamed. A failed write (ENOSPC, EIO, EFBIG) throws
/// IoError naming the file and the OS's reason and leaves nothing under either name.
void write_text_file(const std::filesystem::path& file, std::string_view text);

}  // namespace semsuper::io
