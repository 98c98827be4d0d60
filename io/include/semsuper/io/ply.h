// PLY point clouds (binary little-endian or ASCII) for surfel maps: opens in MeshLab, CloudCompare,
// Open3D. Every attribute is optional except positions.
#pragma once
#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

namespace semsuper::io {

/// Structure of arrays; each non-empty attribute has one entry per point.
struct PointCloud {
  std::vector<std::array<float, 3>> positions;      ///< x, y, z (metres)
  std::vector<std::array<float, 3>> normals;        ///< nx, ny, nz
  std::vector<std::array<std::uint8_t, 3>> colors;  ///< red, green, blue
  std::vector<float> radius;
  std::vector<float> confidence;
  std::vector<std::uint8_t> label;
  std::uint32_t score_count = 0;  ///< classes; scores has score_count values per point
  std::vector<float> scores;      ///< point-major: scores[i * score_count + c] (score_0 ...)

  std::size_t size() const { return positions.size(); }
};

enum class PlyFormat { binary, ascii };

/// Writes atomically. Throws IoError when attribute sizes disagree or the write fails.
void write_ply(const std::filesystem::path& file, const PointCloud& cloud,
               PlyFormat format = PlyFormat::binary);

/// Reads what write_ply writes (and other vertex-only PLYs with float / uchar properties).
/// Throws IoError naming the file and the reason.
PointCloud read_ply(const std::filesystem::path& file);

}  // namespace semsuper::io
