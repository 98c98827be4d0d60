// Command recording: many dispatches per submit, explicit barriers, named GPU timestamps.
#pragma once
#include <vulkan/vulkan.h>

#include <array>
#include <cstdint>
#include <initializer_list>
#include <string>
#include <type_traits>
#include <vector>

#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/kernel.h"

namespace semsuper::engine {

class Context;

/// A resource bound to a kernel binding: a buffer (storage or uniform, as the kernel declares)
/// or a storage image. Plain view; the resource must outlive the submit.
struct Resource {
  Resource(const Buffer& b) : buffer(b.handle()) {}  // NOLINT: implicit by design
  Resource(const Image& i) : view(i.view()) {}       // NOLINT
  VkBuffer buffer = VK_NULL_HANDLE;
  VkImageView view = VK_NULL_HANDLE;
};

/// Number of invocations wanted in each dimension; the recorder divides by the workgroup size,
/// rounding up, so kernels must bounds-check their invocation id.
struct Extent3 {
  std::uint32_t x = 1, y = 1, z = 1;
};

/// GPU time of a named stage (nanoseconds between its two timestamps).
struct StageTime {
  std::string name;
  double gpu_ms = 0.0;
};

/// Records dispatches into one command buffer, submits once, waits. Reusable: begin() starts a
/// new recording (and recycles descriptor sets and timestamps of the previous one).
class Recorder {
 public:
  explicit Recorder(Context& context, std::uint32_t max_stages = 128);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  void begin();

  /// Binds `resources` to bindings 0..n-1, pushes `params` and dispatches enough workgroups to
  /// cover `invocations`. Does not add a barrier: call barrier() before reading the outputs.
  template <class Params>
  void dispatch(const Kernel& kernel, std::initializer_list<Resource> resources,
                const Params& params, Extent3 invocations) {
    static_assert(std::is_trivially_copyable_v<Params>);
    static_assert(sizeof(Params) <= 128, "push constants are limited to 128 bytes");
    dispatch_raw(kernel, resources, &params, sizeof(Params), invocations);
  }
  void dispatch_raw(const Kernel& kernel, std::initializer_list<Resource> resources,
                    const void* params, std::uint32_t params_bytes, Extent3 invocations);

  /// Makes all earlier shader and transfer writes visible to later shader, transfer and host
  /// reads and writes.
  void barrier();
  void copy(const Buffer& src, const Buffer& dst, VkDeviceSize bytes);
  /// Fills a buffer with a 32-bit pattern (zero by default).
  void fill(const Buffer& dst, std::uint32_t value = 0);

  /// Named stages, measured with GPU timestamps. Stages may not nest.
  void begin_stage(const std::string& name);
  void end_stage();

  /// Ends the recording, submits, waits, and reads back the stage timings.
  void submit_and_wait();
  /// submit_and_wait in two halves, so that the host works while the device runs: submit()
  /// ends the recording and submits it (with the recorder's own fence); wait() waits for it and
  /// reads back the stage timings. Until wait(), the recorder cannot begin() again, and nothing
  /// the submission writes may be read. The destructor waits for a submission still running.
  void submit();
  void wait();
  bool in_flight() const { return in_flight_; }

  const std::vector<StageTime>& stage_times() const { return stage_times_; }
  /// With Context::profile_kernels: GPU time per kernel name over the last submission, in the
  /// order the kernels were first dispatched (the first kMaxProfiledDispatches dispatches).
  const std::vector<StageTime>& kernel_times() const { return kernel_times_; }
  static constexpr std::uint32_t kMaxProfiledDispatches = 1024;
  std::uint32_t dispatch_count() const { return dispatch_count_; }

 private:
  VkDescriptorSet allocate_set(VkDescriptorSetLayout layout);
  void flush_for_debug();
  void begin_command_buffer();

  Context& context_;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  std::vector<VkDescriptorPool> descriptor_pools_;
  std::size_t current_descriptor_pool_ = 0;
  VkQueryPool query_pool_ = VK_NULL_HANDLE;
  std::uint32_t max_stages_;
  std::vector<std::string> stage_names_;
  bool stage_open_ = false;
  bool recording_ = false;
  bool in_flight_ = false;
  VkFence fence_ = VK_NULL_HANDLE;  // submit() / wait()
  std::vector<StageTime> stage_times_;
  std::uint32_t dispatch_count_ = 0;
  VkQueryPool kernel_pool_ = VK_NULL_HANDLE;  // profile_kernels: 2 timestamps a dispatch
  std::vector<std::string> kernel_names_;
  std::vector<StageTime> kernel_times_;
};

}  // namespace semsuper::engine
