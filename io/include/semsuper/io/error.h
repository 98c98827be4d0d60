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

}  // namespace semsuper::io
