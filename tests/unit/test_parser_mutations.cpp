// Seeded mutation testing of every parser that reads user files: valid files are corrupted
// (bit flips, random bytes, truncation, duplicated and deleted spans) and parsed. Each must
// either succeed or throw io::IoError (which names the file): no crash, no other exception,
// no unbounded allocation. Deterministic for the seeds below.
#include <unistd.h>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>

#include "semsuper/io/camera_file.h"
#include "semsuper/io/error.h"
#include "semsuper/io/json.h"
#include "semsuper/io/npy.h"
#include "semsuper/io/ply.h"
#include "semsuper/io/tracks.h"

using namespace semsuper;
namespace fs = std::filesystem;

namespace {
const fs::path kData = SEMSUPER_TEST_DATA_DIR;

std::string mutate(std::string s, std::mt19937& rng) {
  std::uniform_int_distribution<int> kind(0, 5), byte(0, 255);
  const int edits = 1 + static_cast<int>(rng() % 4);
  for (int e = 0; e < edits && !s.empty(); ++e) {
    std::uniform_int_distribution<std::size_t> at(0, s.size() - 1);
    switch (kind(rng)) {
      case 0:
        s[at(rng)] ^= static_cast<char>(1 << (rng() % 8));
        break;  // bit flip
      case 1:
        s[at(rng)] = static_cast<char>(byte(rng));
        break;  // random byte
      case 2:
        s.resize(at(rng));
        break;  // truncate
      case 3: {
        const auto p = at(rng);
        s.insert(p, s.substr(p, rng() % 64));
        break;
      }  // duplicate
      case 4: {
        const auto p = at(rng);
        s.erase(p, rng() % 16);
        break;
      }  // delete
      case 5:
        s.insert(at(rng), std::string(1 + rng() % 8, static_cast<char>(byte(rng))));
        break;
    }
  }
  return s;
}

// Runs `parse` on `iterations` mutants of `seed_file`, written to a file with the same extension.
void fuzz(const fs::path& seed_file, const std::function<void(const fs::path&)>& parse,
          int iterations, std::uint32_t seed) {
  const std::string original = io::read_file(seed_file);
  REQUIRE_NOTHROW(parse(seed_file));  // the seed itself is valid
  // Per process too: ctest runs test cases in parallel processes, and two may share a seed.
  const auto dir = fs::temp_directory_path() /
                   ("semsuper-mutate-" + std::to_string(::getpid()) + "-" + std::to_string(seed));
  fs::create_directories(dir);
  const fs::path file = dir / ("mutant" + seed_file.extension().string());
  // SEMSUPER_MUTATION_SCALE=N runs N times more mutants (for sanitizer builds).
  if (const char* scale = std::getenv("SEMSUPER_MUTATION_SCALE"))
    iterations *= std::max(1, std::atoi(scale));
  std::mt19937 rng(seed);
  int rejected = 0;
  for (int i = 0; i < iterations; ++i) {
    const std::string m = mutate(original, rng);
    { std::ofstream(file, std::ios::binary | std::ios::trunc) << m; }
    try {
      parse(file);
    } catch (const io::IoError& e) {
      ++rejected;
      REQUIRE(std::string(e.what()).find(file.string()) != std::string::npos);  // names the file
    } catch (const std::exception& e) {
      FAIL_CHECK("mutant " << i << " of " << seed_file.filename()
                           << " threw a non-IoError: " << e.what());
    }
  }
  CHECK(rejected > iterations / 20);  // the mutations do reach the error paths
  fs::remove_all(dir);
}
}  // namespace

TEST_CASE("mutated .npy and pickle files are rejected cleanly", "[io][mutation]") {
  fuzz(
      kData / "npy/i8_3d_fortran.npy", [](const fs::path& f) { io::read_npy(f); }, 400, 1);
  fuzz(
      kData / "npy/f4_v3.npy", [](const fs::path& f) { io::read_npy(f); }, 200, 2);
  fuzz(
      kData / "tracks/gt_dict.npy", [](const fs::path& f) { io::read_npy_pickle(f); }, 800, 3);
  fuzz(
      kData / "tracks/gt_dict.npy", [](const fs::path& f) { io::read_tracks(f); }, 400, 4);
}

TEST_CASE("mutated track, VIA, camera and class files are rejected cleanly", "[io][mutation]") {
  const auto dir = fs::temp_directory_path() / "semsuper-mutate-seeds";
  fs::create_directories(dir);
  const auto t = io::read_tracks(kData / "tracks/gt_dict.npy");
  io::write_tracks(dir / "t.json", t);
  io::write_tracks(dir / "t.csv", t);
  io::write_camera_json(dir / "camera.json", io::camera_preset("super-v2"));
  {
    std::ofstream(dir / "camera.yaml")
        << "fx: 768.9\nfy: 768.9\ncx: 292.9\ncy: 291.6\nwidth: 640\nheight: 480\n";
  }
  io::write_class_table(dir / "classes.json", io::python_super_classes());
  // The others' camera files the same reader takes (ROS, OpenCV, Open3D).
  {
    std::ofstream(dir / "ros.yaml")
        << "image_width: 640\nimage_height: 480\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: "
           "[520.9, 0, 325.1, 0, 521.0, 249.7, 0, 0, 1]\ndistortion_coefficients:\n  rows: 1\n  "
           "cols: 5\n  data: [0, 0, 0, 0, 0]\n";
    std::ofstream(dir / "opencv.yml")
        << "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: "
           "!!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 5.2e+02, 0., 3.2e+02, "
           "0., 5.2e+02, 2.4e+02, 0., 0., 1. ]\n";
    std::ofstream(dir / "open3d.json") << R"({"width": 640, "height": 480, "intrinsic_matrix": )"
                                          R"([520.9, 0, 0, 0, 521.0, 0, 325.1, 249.7, 1]})";
  }
  auto tracks = [](const fs::path& f) { io::read_tracks(f); };
  fuzz(dir / "t.json", tracks, 300, 5);
  fuzz(dir / "t.csv", tracks, 300, 6);
  fuzz(kData / "tracks/via.json", tracks, 300, 7);
  fuzz(kData / "tracks/tracks_fp2_fortran.npy", tracks, 200, 8);
  fuzz(
      dir / "camera.json", [](const fs::path& f) { io::read_camera_file(f); }, 300, 9);
  fuzz(
      dir / "camera.yaml", [](const fs::path& f) { io::read_camera_file(f); }, 300, 10);
  fuzz(
      dir / "classes.json", [](const fs::path& f) { io::read_class_table(f); }, 300, 11);
  auto camera = [](const fs::path& f) { io::read_camera_file(f); };
  fuzz(dir / "ros.yaml", camera, 300, 12);
  fuzz(dir / "opencv.yml", camera, 300, 13);
  fuzz(dir / "open3d.json", camera, 300, 14);
  fs::remove_all(dir);
}

TEST_CASE("mutated PLY files are rejected cleanly", "[io][mutation]") {
  const auto dir = fs::temp_directory_path() / "semsuper-mutate-ply";
  fs::create_directories(dir);
  io::PointCloud c;
  c.score_count = 2;
  for (int i = 0; i < 20; ++i) {
    const float v = static_cast<float>(i);
    c.positions.push_back({v, -v, 0.1f * v});
    c.normals.push_back({0, 0, -1});
    c.colors.push_back({10, 20, 30});
    c.radius.push_back(0.001f);
    c.label.push_back(1);
    c.scores.insert(c.scores.end(), {0.25f, 0.75f});
  }
  io::write_ply(dir / "b.ply", c, io::PlyFormat::binary);
  io::write_ply(dir / "a.ply", c, io::PlyFormat::ascii);
  fuzz(
      dir / "b.ply", [](const fs::path& f) { io::read_ply(f); }, 400, 12);
  fuzz(
      dir / "a.ply", [](const fs::path& f) { io::read_ply(f); }, 400, 13);
  fs::remove_all(dir);
}
