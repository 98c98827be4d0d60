// A helper thread for the chunks of a loop's steps (implementation detail of tracker/): the
// conjugate gradients' products and preconditioner.
#pragma once
#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>

namespace semsuper::tracker::detail {

// run(chunks, f) calls f(c) for each chunk c once, on whichever thread claims it first, and
// returns when all are done. The caller claims chunks too, so on a busy machine it runs them
// all rather than wait for a helper that got no core (a helper that only spun made CG 3-6x
// slower with the other core busy); it waits only for a chunk the helper has begun. Between
// steps the helper spins for up to kSpin (a CG step's halves are ~0.05 ms apart), then sleeps
// on a futex (std::atomic::wait). Chunks must not throw.
class StepHelper {
 public:
  explicit StepHelper(bool parallel) {
    if (parallel) thread_ = std::thread([this] { serve(); });
  }
  ~StepHelper() {
    if (!thread_.joinable()) return;
    stop_.store(true, std::memory_order_release);
    claim_.store(++generation_ << 32, std::memory_order_release);  // no chunks: wakes it
    claim_.notify_one();
    thread_.join();
  }
  StepHelper(const StepHelper&) = delete;
  StepHelper& operator=(const StepHelper&) = delete;
  template <class F>
  void run(std::uint32_t chunks, F& f) {  // chunks < 256
    if (!thread_.joinable()) {
      for (std::uint32_t c = 0; c < chunks; ++c) f(c);
      return;
    }
    task_ = [](void* context, std::uint32_t c) { (*static_cast<F*>(context))(c); };
    context_ = &f;
    done_.store(0, std::memory_order_relaxed);
    claim_.store((++generation_ << 32) | (std::uint64_t{chunks} << 16), std::memory_order_release);
    claim_.notify_one();
    work(generation_, false);
    const auto start = std::chrono::steady_clock::now();
    for (std::uint32_t d; (d = done_.load(std::memory_order_acquire)) != chunks;)
      if (std::chrono::steady_clock::now() - start > kSpin)
        done_.wait(d, std::memory_order_acquire);
  }

 private:
  static constexpr auto kSpin = std::chrono::microseconds(50);
  // claim_: generation (32 bits), chunks (16), claimed from the front (8), from the back (8).
  static std::uint32_t generation_of(std::uint64_t c) {
    return static_cast<std::uint32_t>(c >> 32);
  }
  static std::uint32_t chunks_of(std::uint64_t c) { return (c >> 16) & 0xffff; }
  static std::uint32_t front_of(std::uint64_t c) { return (c >> 8) & 0xff; }
  static std::uint32_t back_of(std::uint64_t c) { return c & 0xff; }
  void work(std::uint64_t generation, bool from_back) {
    std::uint64_t c = claim_.load(std::memory_order_acquire);
    while (generation_of(c) == static_cast<std::uint32_t>(generation) &&
           front_of(c) + back_of(c) < chunks_of(c))
      if (claim_.compare_exchange_weak(c, c + (from_back ? 1 : 0x100), std::memory_order_acq_rel,
                                       std::memory_order_acquire)) {
        // task_ was written before the claimed generation
        task_(context_, from_back ? chunks_of(c) - 1 - back_of(c) : front_of(c));
        if (done_.fetch_add(1, std::memory_order_acq_rel) + 1 == chunks_of(c)) done_.notify_one();
        c = claim_.load(std::memory_order_acquire);
      }
  }
  void serve() {
    std::uint32_t seen = 0;
    auto idle = std::chrono::steady_clock::now();
    for (;;) {
      const std::uint64_t c = claim_.load(std::memory_order_acquire);
      if (generation_of(c) != seen) {
        seen = generation_of(c);
        work(seen, true);
        idle = std::chrono::steady_clock::now();
      } else if (stop_.load(std::memory_order_acquire)) {
        return;
      } else if (std::chrono::steady_clock::now() - idle > kSpin) {
        claim_.wait(c, std::memory_order_acquire);
      }
    }
  }
  void (*task_)(void*, std::uint32_t) = nullptr;
  void* context_ = nullptr;
  std::atomic<std::uint64_t> claim_ = 0;
  std::atomic<std::uint32_t> done_ = 0;
  std::atomic<bool> stop_ = false;
  std::uint64_t generation_ = 0;  // the caller's
  std::thread thread_;
};

}  // namespace semsuper::tracker::detail
