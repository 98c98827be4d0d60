// The solver's reduction pattern: kernels write one fixed-layout row of partial sums per
// workgroup (shaders/include/reduce.glsl); the host adds the rows in double, in index order.
#pragma once
#include <cstdint>
#include <span>
#include <vector>

#include "semsuper/engine/buffer.h"
#include "semsuper/engine/kernel.h"
#include "semsuper/engine/recorder.h"

namespace semsuper::tracker {

/// Sums `rows` (each `width` floats, row-major) in double, in index order.
std::vector<double> sum_rows(std::span<const float> rows, std::uint32_t width);

/// CPU reference of partial_sums.comp: the per-workgroup partial sums, in double, for workgroups
/// that each cover `rows_per_group` consecutive rows. Size: group_count * width.
std::vector<double> partial_sums_reference(std::span<const float> rows, std::uint32_t width,
                                           std::uint32_t rows_per_group);

/// partial_sums.comp: `row_count` rows of `width` floats -> one row of float sums per workgroup.
class PartialSumsKernel {
 public:
  static constexpr std::uint32_t kMaxWidth = 128;
  static constexpr std::uint32_t kLocalSize = 256;

  /// `rows_per_invocation` rows are summed in registers by each invocation before the
  /// workgroup reduction; more means fewer partial rows to read back.
  PartialSumsKernel(engine::Context& context, std::uint32_t width,
                    std::uint32_t rows_per_invocation = 4);

  std::uint32_t width() const { return width_; }
  std::uint32_t rows_per_group() const { return kLocalSize * rows_per_invocation_; }
  std::uint32_t group_count(std::uint32_t row_count) const;

  /// `partials` must hold group_count(row_count) * width floats.
  void record(engine::Recorder& recorder, const engine::Buffer& rows, std::uint32_t row_count,
              const engine::Buffer& partials) const;

 private:
  engine::Kernel kernel_;
  std::uint32_t width_;
  std::uint32_t rows_per_invocation_;
};

}  // namespace semsuper::tracker
