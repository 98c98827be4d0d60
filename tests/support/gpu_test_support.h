// Shared helpers of the kernel tests.
#pragma once
#include <string>
#include <vector>

#include "semsuper/engine/context.h"

namespace semsuper::test {

inline constexpr int kSkipExitCode = 77;

/// The test process's Vulkan context (validation on). Skips or fails the run without a device.
engine::Context& gpu();

/// Validation messages since the last call (and clears them).
std::vector<std::string> take_validation_messages();

}  // namespace semsuper::test

/// Asserts that nothing since the last check raised a Vulkan validation message.
#define REQUIRE_NO_VALIDATION_MESSAGES()                                             \
  do {                                                                               \
    const auto semsuper_messages_ = ::semsuper::test::take_validation_messages();    \
    INFO((semsuper_messages_.empty() ? std::string() : semsuper_messages_.front())); \
    REQUIRE(semsuper_messages_.empty());                                             \
  } while (0)
