// NumPy .npy files (format versions 1-3) and the pickled Python objects some of them hold.
#pragma once
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace semsuper::io {

/// Numeric element types numpy writes.
enum class DType { b1, i1, u1, i2, u2, i4, u4, i8, u8, f2, f4, f8 };
std::size_t dtype_size(DType t);
const char* dtype_name(DType t);  ///< numpy's name: "float32", ...

/// An n-d array in C (row-major) order and native byte order, whatever the file used.
struct NdArray {
  DType dtype = DType::f4;
  std::vector<std::size_t> shape;
  std::vector<std::byte> data;

  std::size_t size() const;  ///< number of elements
  /// All elements converted to double / float, in C order.
  std::vector<double> to_doubles() const;
  std::vector<float> to_floats() const;
  std::string shape_string() const;  ///< "(3, 480, 640)"
};

/// Builds an NdArray from a numpy dtype string ("<f4", ">i8", "|u1", "float32"), a shape, the
/// Fortran-order flag and raw element bytes. Throws std::runtime_error on anything else.
NdArray make_ndarray(std::string_view descr, std::vector<std::size_t> shape, bool fortran_order,
                     std::span<const std::byte> raw);

/// Parses a numeric .npy. Pickled-object arrays are rejected (use read_npy_pickle). Throws
/// IoError naming `source` and the reason.
NdArray parse_npy(std::span<const std::byte> bytes, const std::filesystem::path& source);
NdArray read_npy(const std::filesystem::path& file);

/// Writes a little-endian, C-order, version 1 .npy (atomically).
void write_npy(const std::filesystem::path& file, const NdArray& array);
/// Convenience: float32 array of `shape`.
NdArray make_float_array(std::vector<std::size_t> shape, std::span<const float> values);

// --- Pickle -----------------------------------------------------------------------------------

/// The Python values the supported pickles contain.
struct PyValue;
using PyPtr = std::shared_ptr<PyValue>;
struct PyValue {
  enum class Kind {
    none,
    boolean,
    integer,
    real,
    str,
    bytes,
    list,
    tuple,
    dict,
    ndarray,
    global,
    dtype,
    mark
  };
  Kind kind = Kind::none;
  std::int64_t integer = 0;
  double real = 0.0;
  std::string text;                           // str, bytes; global: "module.name"; dtype: descr
  std::vector<PyPtr> items;                   // list, tuple
  std::vector<std::pair<PyPtr, PyPtr>> dict;  // dict, in insertion order
  NdArray array;                              // ndarray (numeric)
  std::vector<PyPtr> objects;                 // ndarray of dtype object
  std::vector<std::size_t> object_shape;
  int depth = 0;  // nesting depth (bounded while unpickling)

  /// dict lookup by str key; nullptr if absent or not a dict.
  const PyValue* find(std::string_view key) const;
  const char* kind_name() const;
};

/// Unpickles protocols 2-5, limited to what numpy's np.save(allow_pickle=True) writes for dicts,
/// lists and tuples of numbers, strings and numeric arrays. Any other class is refused with a
/// clear message (nothing is executed). Throws IoError naming `source`.
PyPtr unpickle(std::span<const std::byte> bytes, const std::filesystem::path& source);

/// Reads an object .npy (dtype '|O'): returns the pickled object, e.g. the dict of
/// `np.save('gt.npy', {'gt': {...}})`. A 0-d object array yields its element.
PyPtr read_npy_pickle(const std::filesystem::path& file);
PyPtr parse_npy_pickle(std::span<const std::byte> bytes, const std::filesystem::path& source);

}  // namespace semsuper::io
