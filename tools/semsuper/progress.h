// Progress of long runs: a bar with frames per second and ETA on a terminal, plain log lines
// (about every 10%) otherwise.
#pragma once
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace semsuper::tools {

class Progress {
 public:
  Progress(std::string what, std::uint32_t total)
      : what_(std::move(what)),
        total_(total),
        tty_(isatty(fileno(stderr)) != 0),
        start_(std::chrono::steady_clock::now()) {}

  void update(std::uint32_t done) {
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const double fps = s > 0 ? done / s : 0;
    const double eta = fps > 0 ? (total_ - done) / fps : 0;
    if (tty_) {
      const int width = 30, filled = total_ ? static_cast<int>(width * done / total_) : width;
      std::fprintf(stderr, "\r%s [%s%s] %u/%u  %.1f frames/s  ETA %.0f s ", what_.c_str(),
                   std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(), done,
                   total_, fps, eta);
      if (done == total_) std::fprintf(stderr, "\n");
    } else if (done == total_ || done == 1 || (total_ >= 10 && done % (total_ / 10) == 0)) {
      std::fprintf(stderr, "%s: %u/%u frames, %.1f frames/s, ETA %.0f s\n", what_.c_str(), done,
                   total_, fps, eta);
    }
  }

 private:
  std::string what_;
  std::uint32_t total_;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace semsuper::tools
