// .npy (versions 1-3, byte orders, C and Fortran order, dtypes) and the restricted unpickler,
// on files written by Debian's numpy (tests/data/make_fixtures.py).
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>

#include "semsuper/io/error.h"
#include "semsuper/io/json.h"
#include "semsuper/io/npy.h"

using namespace semsuper;
namespace fs = std::filesystem;

namespace {
const fs::path kData = SEMSUPER_TEST_DATA_DIR;
const std::vector<double> kBase = {-1, -0.5, 0, 0.5, 1, 1.5, 2, 2.5, 3, 3.5, 4, 4.5};
}  // namespace

TEST_CASE("npy: numeric dtypes, byte orders and memory orders as numpy writes them", "[io][npy]") {
  const auto f4 = io::read_npy(kData / "npy/f4_c.npy");
  CHECK(f4.dtype == io::DType::f4);
  CHECK(f4.shape == std::vector<std::size_t>{3, 4});
  CHECK(f4.to_doubles() == kBase);
  // Fortran order is returned in C order.
  const auto f8 = io::read_npy(kData / "npy/f8_fortran.npy");
  CHECK(f8.dtype == io::DType::f8);
  CHECK(f8.to_doubles() == kBase);
  const auto i8 = io::read_npy(kData / "npy/i8_3d_fortran.npy");
  REQUIRE(i8.shape == std::vector<std::size_t>{2, 3, 4});
  const auto v = i8.to_doubles();
  for (std::size_t i = 0; i < 24; ++i) REQUIRE(v[i] == static_cast<double>(i));
  // Big endian.
  const auto i2 = io::read_npy(kData / "npy/i2_big.npy");
  CHECK(i2.dtype == io::DType::i2);
  std::vector<double> doubled;
  for (double b : kBase) doubled.push_back(std::trunc(2 * b));
  CHECK(i2.to_doubles() == doubled);
  CHECK(io::read_npy(kData / "npy/u1.npy").to_doubles()[11] == 11.0);
  const auto b1 = io::read_npy(kData / "npy/b1.npy").to_doubles();
  CHECK(b1[0] == 1.0);
  CHECK(b1[1] == 0.0);
  CHECK(b1[3] == 1.0);
  CHECK(io::read_npy(kData / "npy/f2.npy").to_doubles() == kBase);  // halves are exact here
  // Format versions 2 and 3.
  CHECK(io::read_npy(kData / "npy/u4_v2.npy").to_doubles()[5] == 5.0);
  CHECK(io::read_npy(kData / "npy/f4_v3.npy").to_doubles() == kBase);
}

TEST_CASE("npy: unsupported or broken files are one clear error naming the file", "[io][npy]") {
  CHECK_THROWS_WITH(io::read_npy(kData / "npy/complex.npy"),
                    Catch::Contains("complex.npy") && Catch::Contains("unsupported dtype"));
  CHECK_THROWS_WITH(io::read_npy(kData / "tracks/gt_dict.npy"), Catch::Contains("pickled"));
  CHECK_THROWS_WITH(io::read_npy(kData / "nothing.npy"), Catch::Contains("no such file"));
  const std::string good = io::read_file(kData / "npy/f4_c.npy");
  const std::string truncated = good.substr(0, good.size() - 3);
  CHECK_THROWS_WITH(io::parse_npy(std::as_bytes(std::span<const char>(truncated)), "t.npy"),
                    Catch::Contains("t.npy") && Catch::Contains("truncated"));
  const std::string not_npy = "hello world, not numpy";
  CHECK_THROWS_WITH(io::parse_npy(std::as_bytes(std::span<const char>(not_npy)), "x.npy"),
                    Catch::Contains("magic"));
}

TEST_CASE("npy: write_npy round-trips through read_npy", "[io][npy]") {
  const auto dir = fs::temp_directory_path() / "semsuper-npy-test";
  fs::create_directories(dir);
  const std::vector<float> values = {1.5f, -2.0f, 3.25f, 0.0f, 7.0f, 1e-3f};
  io::write_npy(dir / "a.npy", io::make_float_array({2, 3}, values));
  const auto a = io::read_npy(dir / "a.npy");
  CHECK(a.shape == std::vector<std::size_t>{2, 3});
  CHECK(a.to_floats() == values);
  fs::remove_all(dir);
}

TEST_CASE("pickle: the dict of arrays np.save writes is read, and foreign classes are refused",
          "[io][pickle]") {
  const auto root = io::read_npy_pickle(kData / "tracks/gt_dict.npy");
  REQUIRE(root->kind == io::PyValue::Kind::dict);
  const auto* gt = root->find("gt");
  REQUIRE(gt);
  const auto* f10 = gt->find("000010");
  REQUIRE(f10);
  REQUIRE(f10->kind == io::PyValue::Kind::ndarray);
  CHECK(f10->array.shape == std::vector<std::size_t>{3, 3});
  CHECK(f10->array.to_doubles() == std::vector<double>{11, 21, 1, 31, 41, 0, 51, 61, 1});
  CHECK(root->find("super"));

  // A pickle that names another class (os.system) is refused, not executed.
  const std::string evil =
      "\x80\x03"
      "cos\nsystem\n"
      "X\x02\x00\x00\x00ls"
      "\x85R.";
  CHECK_THROWS_WITH(io::unpickle(std::as_bytes(std::span<const char>(evil)), "evil.npy"),
                    Catch::Contains("os.system") && Catch::Contains("does not load"));
  const std::string unknown_op = "\x80\x03\xff.";
  CHECK_THROWS_WITH(io::unpickle(std::as_bytes(std::span<const char>(unknown_op)), "u.npy"),
                    Catch::Contains("unsupported pickle opcode"));
}
