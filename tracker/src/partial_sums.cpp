#include "semsuper/tracker/partial_sums.h"

#include "kernel_setup.h"

#include <semsuper/kernel_params.h>

#include <stdexcept>
#include <string>

#include "semsuper/engine/context.h"
#include "semsuper/shaders/kernel_id.h"

namespace semsuper::tracker {

static_assert(sizeof(gpu::PartialSumsParams) == 16);

std::vector<double> sum_rows(std::span<const float> rows, std::uint32_t width) {
  if (width == 0 || rows.size() % width != 0)
    throw std::invalid_argument("sum_rows: " + std::to_string(rows.size()) +
                                " values are not rows of " + std::to_string(width));
  std::vector<double> total(width, 0.0);
  for (std::size_t i = 0; i < rows.size(); ++i) total[i % width] += rows[i];
  return total;
}

std::vector<double> partial_sums_reference(std::span<const float> rows, std::uint32_t width,
                                           std::uint32_t rows_per_group) {
  const std::size_t row_count = rows.size() / width;
  const std::size_t groups = (row_count + rows_per_group - 1) / rows_per_group;
  std::vector<double> partials(groups * width, 0.0);
  for (std::size_t r = 0; r < row_count; ++r)
    for (std::uint32_t k = 0; k < width; ++k)
      partials[(r / rows_per_group) * width + k] += rows[r * width + k];
  return partials;
}

namespace {
engine::KernelDesc partial_sums_desc(std::uint32_t width) {
  auto d = detail::kernel_desc(
      shaders::KernelId::partial_sums,
      {engine::BindingKind::storage_buffer, engine::BindingKind::storage_buffer},
      sizeof(gpu::PartialSumsParams), false, {width});
  d.local_size = {PartialSumsKernel::kLocalSize, 1, 1};
  return d;
}
}  // namespace

PartialSumsKernel::PartialSumsKernel(engine::Context& context, std::uint32_t width,
                                     std::uint32_t rows_per_invocation)
    : kernel_(context, (width >= 1 && width <= kMaxWidth && rows_per_invocation >= 1)
                           ? partial_sums_desc(width)
                           : throw std::invalid_argument("partial_sums: width must be 1.." +
                                                         std::to_string(kMaxWidth) +
                                                         " and rows_per_invocation >= 1")),
      width_(width),
      rows_per_invocation_(rows_per_invocation) {
  // reduce.glsl keeps 64 subgroup slots: the device's subgroups must not be smaller than 4.
  if (context.info().limits.subgroup_size * 64 < kLocalSize)
    throw std::runtime_error("partial_sums: subgroup size " +
                             std::to_string(context.info().limits.subgroup_size) +
                             " is below the 4 the reduction supports");
}

std::uint32_t PartialSumsKernel::group_count(std::uint32_t row_count) const {
  return (row_count + rows_per_group() - 1) / rows_per_group();
}

void PartialSumsKernel::record(engine::Recorder& recorder, const engine::Buffer& rows,
                               std::uint32_t row_count, const engine::Buffer& partials) const {
  const std::uint64_t row_bytes = std::uint64_t{width_} * sizeof(float);
  if (rows.size_bytes() < row_count * row_bytes ||
      partials.size_bytes() < group_count(row_count) * row_bytes)
    throw std::invalid_argument("partial_sums: buffers too small for " + std::to_string(row_count) +
                                " rows of " + std::to_string(width_));
  gpu::PartialSumsParams p{};
  p.row_count = row_count;
  p.rows_per_invocation = rows_per_invocation_;
  const std::uint32_t invocations = group_count(row_count) * kLocalSize;
  recorder.dispatch(kernel_, {rows, partials}, p, {invocations, 1, 1});
  recorder.barrier();
}

}  // namespace semsuper::tracker
