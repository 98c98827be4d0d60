// Errors reading or writing files: always name the file and the reason.
#pragma once
#include <filesystem>
#include <stdexcept>
#include <string>

namespace semsuper::io {

class IoError : public std::runtime_error {
 public:
  IoError(const std::filesystem::path& file, const std::string& reason)
      : std::runtime_error(file.string() + ": " + reason), file_(file) {}
  const std::filesystem::path& file() const noexcept { return file_; }

 private:
  std::filesystem::path file_;
};

/// Prints "semsuper: warning: <line>" on stderr the first time `key` is given in this process (a
/// file read twice, e.g. by a probe and then for real, warns once). Thread-safe.
void warn_once(const std::string& key, const std::string& line);

}  // namespace semsuper::io

namespace semsuper {

/// Wrong use of an option or parameter the user chose (a bad value, an option that does not
/// apply), thrown by the libraries a front end drives: the command line prints it with a hint to
/// --help and exits 2, Python raises ValueError.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace semsuper
