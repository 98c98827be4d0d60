// numpy arrays in and out of the module: checked views of the caller's arrays (no copy when the
// dtype and layout already fit) and arrays that take over a std::vector (no copy either).
#pragma once
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace semsuper::python {

namespace py = pybind11;

/// A wrong argument: raised as ValueError, the message naming the argument.
class ArgumentError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// "float32 (120, 160)": an array's dtype and shape, for messages.
inline std::string describe(const py::array& a) {
  std::string s = py::str(a.dtype()).cast<std::string>() + " (";
  for (py::ssize_t d = 0; d < a.ndim(); ++d)
    s += (d ? ", " : "") + std::to_string(a.shape(d)) + (a.ndim() == 1 ? "," : "");
  return s + ")";
}

/// `obj` as a numpy array (a list or other array-like is converted; an array is taken as is).
inline py::array to_array(const py::handle& obj, const std::string& name) {
  if (py::isinstance<py::array>(obj)) return py::reinterpret_borrow<py::array>(obj);
  if (!obj.is_none() && !py::isinstance<py::str>(obj) && !py::isinstance<py::bytes>(obj)) {
    auto a = py::array::ensure(obj);  // lists, array-likes; null (error cleared) if it is not one
    if (a && a.dtype().kind() != 'O') return a;
  }
  throw ArgumentError(name + ": expected a numpy array, got " +
                      py::str(py::type::of(obj)).cast<std::string>());
}

/// True for numpy dtype kind `kind` ('f', 'u', 'i', 'b') of `bytes` bytes.
inline bool has_dtype(const py::array& a, char kind, py::ssize_t bytes) {
  return a.dtype().kind() == kind && a.itemsize() == bytes;
}

/// `a` as a C-contiguous array of T: the caller's memory when it already is one (no copy), a
/// contiguous copy otherwise (a strided view, e.g. a slice or a transpose).
template <class T>
py::array_t<T, py::array::c_style> contiguous(const py::array& a) {
  return py::array_t<T, py::array::c_style>::ensure(a);
}

/// Takes over `v` (no copy): the array owns the vector's memory.
template <class T>
py::array_t<T> to_numpy(std::vector<T>&& v, std::vector<py::ssize_t> shape) {
  auto* owner = new std::vector<T>(std::move(v));
  py::capsule free_when_done(owner, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(shape, owner->data(), free_when_done);
}

}  // namespace semsuper::python
