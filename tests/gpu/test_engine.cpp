// Engine behaviour on the real driver: transfers, recorder contract, timestamps, validation,
// pipeline cache.
#include <semsuper/kernel_params.h>
#include <catch2/catch.hpp>

#include <cstdlib>
#include <filesystem>
#include <glm/vec4.hpp>
#include <numeric>
#include <random>

#include "gpu_test_support.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/error.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/kernel.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/shaders/kernel_id.h"
#include "semsuper/tracker/partial_sums.h"

using namespace semsuper;

TEST_CASE("context reports the limits the engine relies on", "[engine]") {
  auto& ctx = test::gpu();
  const auto& l = ctx.info().limits;
  CHECK(ctx.validation_enabled());
  CHECK(l.max_push_constants_size >= 128);
  CHECK(l.subgroup_arithmetic_in_compute);
  CHECK(l.subgroup_size >= 4);
  CHECK(l.max_compute_workgroup_invocations >= 256);
  CHECK(!ctx.info().name.empty());
  if (const char* ci = std::getenv("CI"); ci && std::string(ci) == "true")
    CHECK(ctx.info().name.find("llvmpipe") != std::string::npos);  // CI runs on lavapipe
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("typed buffers and images round-trip their contents", "[engine]") {
  auto& ctx = test::gpu();
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1e6f, 1e6f);
  for (std::size_t n : {std::size_t{1}, std::size_t{13}, std::size_t{641 * 479}}) {
    std::vector<float> data(n);
    for (auto& x : data) x = u(rng);
    engine::TypedBuffer<float> buffer(ctx, std::span<const float>(data));
    CHECK(buffer.download() == data);
  }
  engine::TypedBuffer<int> small(ctx, 3);
  const std::vector<int> too_many(4, 1);
  CHECK_THROWS_AS(small.upload(too_many), std::out_of_range);

  for (auto [w, h] : {std::pair{1u, 1u}, {13u, 1u}, {641u, 479u}}) {
    std::vector<glm::vec4> texels(std::size_t{w} * h);
    for (auto& t : texels) t = {u(rng), u(rng), u(rng), u(rng)};
    engine::Image image(ctx, w, h, engine::ImageFormat::rgba32f);
    CHECK(image.download<glm::vec4>() == std::vector<glm::vec4>(texels.size(), glm::vec4(0)));
    image.upload<glm::vec4>(texels);
    CHECK(image.download<glm::vec4>() == texels);
  }
  engine::Image wrong(ctx, 4, 4, engine::ImageFormat::r32f);
  CHECK_THROWS_AS(wrong.download<glm::vec4>(), std::invalid_argument);
  CHECK_THROWS_AS(engine::Image(ctx, 0, 4, engine::ImageFormat::r32f), std::invalid_argument);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("host_view reads a buffer in place where its memory is host cached", "[engine]") {
  auto& ctx = test::gpu();
  const std::vector<float> data{1, 2, 3, 4, 5};
  engine::TypedBuffer<float> buffer(ctx, std::span<const float>(data));
  const auto view = buffer.host_view();
  if (view.empty()) {
    SUCCEED("this device's buffers are not host cached: every read is a copy");
  } else {
    CHECK(std::vector<float>(view.begin(), view.end()) == data);
    buffer.upload(std::vector<float>{9}, 2);  // the view is the memory, not a copy
    CHECK(view[2] == 9.0f);
    engine::TypedBuffer<float> moved = std::move(buffer);
    CHECK(moved.host_view().data() == view.data());
    CHECK(buffer.host_view().empty());
  }
  engine::ContextOptions o;
  o.read_in_place = false;
  engine::Context copies(o);
  engine::TypedBuffer<float> copied(copies, std::span<const float>(data));
  CHECK(copied.host_view().empty());
  CHECK(copied.download() == data);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("buffers are move-only owners", "[engine]") {
  auto& ctx = test::gpu();
  engine::TypedBuffer<float> a(ctx, std::vector<float>{1, 2, 3});
  engine::TypedBuffer<float> b = std::move(a);
  CHECK(!a.buffer().valid());
  CHECK(b.download() == std::vector<float>{1, 2, 3});
  static_assert(!std::is_copy_constructible_v<engine::Buffer>);
  static_assert(!std::is_copy_constructible_v<engine::Image>);
  static_assert(!std::is_copy_constructible_v<engine::Kernel>);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("the recorder enforces the kernel contract", "[engine]") {
  auto& ctx = test::gpu();
  tracker::PartialSumsKernel sums(ctx, 3);
  const auto& k = shaders::embedded_kernel(shaders::KernelId::partial_sums);
  engine::Kernel kernel(ctx,
                        {"partial_sums",
                         k.spirv,
                         {engine::BindingKind::storage_buffer, engine::BindingKind::storage_buffer},
                         sizeof(gpu::PartialSumsParams),
                         {256, 1, 1},
                         {3}});
  engine::TypedBuffer<float> rows(ctx, 30), partials(ctx, 3);
  engine::Recorder rec(ctx);
  gpu::PartialSumsParams p{};
  CHECK_THROWS_AS(rec.dispatch(kernel, {rows.buffer(), partials.buffer()}, p, {1, 1, 1}),
                  std::logic_error);  // not recording
  rec.begin();
  CHECK_THROWS_AS(rec.dispatch(kernel, {rows.buffer()}, p, {1, 1, 1}), std::invalid_argument);
  const std::uint32_t wrong_size_params[2] = {0, 0};
  CHECK_THROWS_AS(
      rec.dispatch(kernel, {rows.buffer(), partials.buffer()}, wrong_size_params, {1, 1, 1}),
      std::invalid_argument);
  CHECK_THROWS_AS(
      rec.dispatch(kernel, {rows.buffer(), partials.buffer()}, p, {256u * 70000u, 1, 1}),
      std::invalid_argument);  // more groups than the device allows
  rec.dispatch(kernel, {rows.buffer(), partials.buffer()}, p, {0, 1, 1});  // empty: no-op
  CHECK(rec.dispatch_count() == 0);
  rec.submit_and_wait();
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("named stages get GPU timestamps, and many dispatches go in one submit", "[engine]") {
  auto& ctx = test::gpu();
  if (!ctx.info().limits.timestamps) SUCCEED("device has no timestamps");
  tracker::PartialSumsKernel sums(ctx, 4);
  std::vector<float> data(4 * 100000, 1.0f);
  engine::TypedBuffer<float> rows(ctx, std::span<const float>(data));
  engine::TypedBuffer<float> partials(ctx, 4 * sums.group_count(100000));
  engine::Recorder rec(ctx);
  for (int repeat = 0; repeat < 2; ++repeat) {  // the recorder is reusable
    rec.begin();
    rec.begin_stage("ten reductions");
    for (int i = 0; i < 10; ++i) sums.record(rec, rows.buffer(), 100000, partials.buffer());
    rec.end_stage();
    rec.begin_stage("one more");
    sums.record(rec, rows.buffer(), 100000, partials.buffer());
    CHECK_THROWS_AS(rec.begin_stage("nested"), std::logic_error);
    rec.end_stage();
    rec.submit_and_wait();
    CHECK(rec.dispatch_count() == 11);
    REQUIRE(rec.stage_times().size() == 2);
    CHECK(rec.stage_times()[0].name == "ten reductions");
    CHECK(rec.stage_times()[0].gpu_ms > 0.0);
    CHECK(rec.stage_times()[1].gpu_ms > 0.0);
    CHECK(rec.stage_times()[0].gpu_ms < 60000.0);
  }
  const auto total = tracker::sum_rows(partials.download(), 4);
  CHECK(total[0] == 100000.0);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("submit() and wait(): the host works while the device runs", "[engine]") {
  auto& ctx = test::gpu();
  tracker::PartialSumsKernel sums(ctx, 4);
  std::vector<float> data(4 * 100000, 1.0f);
  engine::TypedBuffer<float> rows(ctx, std::span<const float>(data));
  engine::TypedBuffer<float> partials(ctx, 4 * sums.group_count(100000));
  engine::Recorder rec(ctx);
  CHECK_THROWS_AS(rec.wait(), std::logic_error);  // nothing submitted
  rec.begin();
  rec.begin_stage("reduction");
  sums.record(rec, rows.buffer(), 100000, partials.buffer());
  rec.submit();
  CHECK(rec.in_flight());
  CHECK_THROWS_AS(rec.begin(), std::logic_error);  // its submission is still running
  // The queue stays usable meanwhile: the flow term uploads its flow field into an image here,
  // a staging copy submitted to the same queue (a host-visible buffer would be a plain memcpy).
  std::vector<glm::vec4> texels(64 * 32);
  for (std::size_t i = 0; i < texels.size(); ++i) texels[i] = glm::vec4(static_cast<float>(i));
  engine::Image image(ctx, 64, 32, engine::ImageFormat::rgba32f);
  image.upload<glm::vec4>(texels);
  rec.wait();
  CHECK_FALSE(rec.in_flight());
  CHECK(tracker::sum_rows(partials.download(), 4)[0] == 100000.0);
  CHECK(image.download<glm::vec4>() == texels);
  if (ctx.info().limits.timestamps) {
    REQUIRE(rec.stage_times().size() == 1);
    CHECK(rec.stage_times()[0].gpu_ms > 0.0);
  }
  {  // a recorder destroyed with its submission running (an exception in the host work) waits
    engine::Recorder abandoned(ctx);
    abandoned.begin();
    sums.record(abandoned, rows.buffer(), 100000, partials.buffer());
    abandoned.submit();
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("profile_kernels: every dispatch timed, summed per kernel", "[engine]") {
  test::gpu();  // skip early without a device
  engine::ContextOptions o;
  o.profile_kernels = true;
  engine::Context ctx(o);
  if (!ctx.info().limits.timestamps) SUCCEED("device has no timestamps");
  REQUIRE(ctx.profile_kernels());
  tracker::PartialSumsKernel four(ctx, 4), two(ctx, 2);
  std::vector<float> data(4 * 100000, 1.0f);
  engine::TypedBuffer<float> rows(ctx, std::span<const float>(data));
  engine::TypedBuffer<float> partials(ctx, 4 * four.group_count(100000));
  engine::Recorder rec(ctx);
  for (int repeat = 0; repeat < 2; ++repeat) {  // the times are those of the last submission
    rec.begin();
    for (int i = 0; i < 3; ++i) four.record(rec, rows.buffer(), 100000, partials.buffer());
    two.record(rec, rows.buffer(), 100000, partials.buffer());
    rec.submit_and_wait();
    REQUIRE(rec.kernel_times().size() == 1);  // both are the kernel partial_sums
    CHECK(rec.kernel_times()[0].name == "partial_sums");
    CHECK(rec.kernel_times()[0].gpu_ms > 0.0);
    CHECK(rec.kernel_times()[0].gpu_ms < 60000.0);
  }
  // Without the switch nothing is timed per kernel.
  engine::Recorder plain(test::gpu());
  plain.begin();
  tracker::PartialSumsKernel other(test::gpu(), 4);
  engine::TypedBuffer<float> rows2(test::gpu(), std::span<const float>(data));
  engine::TypedBuffer<float> partials2(test::gpu(), 4 * other.group_count(100000));
  other.record(plain, rows2.buffer(), 100000, partials2.buffer());
  plain.submit_and_wait();
  CHECK(plain.kernel_times().empty() == !test::gpu().profile_kernels());
}

TEST_CASE("the validation layer is live: misuse is reported", "[engine]") {
  auto& ctx = test::gpu();
  REQUIRE(ctx.validation_enabled());
  // A zero-sized buffer is invalid usage (VUID-VkBufferCreateInfo-size-00912).
  VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  info.size = 0;
  info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  VkBuffer buffer = VK_NULL_HANDLE;
  if (vkCreateBuffer(ctx.device(), &info, nullptr, &buffer) == VK_SUCCESS && buffer)
    vkDestroyBuffer(ctx.device(), buffer, nullptr);
  const auto messages = test::take_validation_messages();
  CHECK(!messages.empty());
}

TEST_CASE("the pipeline cache is written to and read from the cache folder", "[engine]") {
  test::gpu();  // skip early without a device
  const auto dir = std::filesystem::temp_directory_path() /
                   ("semsuper-cache-test-" + std::to_string(std::random_device{}()));
  std::filesystem::path written;
  {
    engine::ContextOptions o;
    o.cache_dir = dir;
    engine::Context ctx(o);
    tracker::PartialSumsKernel sums(ctx, 5);
    written = ctx.save_pipeline_cache();
  }
  REQUIRE(!written.empty());
  CHECK(std::filesystem::file_size(written) >= 32);  // at least the header (lavapipe: only it)
  for (const auto& e : std::filesystem::directory_iterator(dir))  // no temporary files left
    CHECK(e.path().extension() == ".bin");
  {
    engine::ContextOptions o;
    o.cache_dir = dir;
    engine::Context ctx(o);  // loads the file
    tracker::PartialSumsKernel sums(ctx, 5);
    CHECK(ctx.pipeline_cache_path() == written);
  }
  std::filesystem::remove_all(dir);
}

TEST_CASE("device selection by name and index, and unknown names are a clear error", "[engine]") {
  auto& ctx = test::gpu();
  engine::ContextOptions by_index;
  by_index.device = std::to_string(ctx.info().index);
  by_index.persist_pipeline_cache = false;
  CHECK(engine::Context(by_index).info().name == ctx.info().name);
  engine::ContextOptions by_name;
  by_name.device = ctx.info().name.substr(0, 4);
  by_name.persist_pipeline_cache = false;
  CHECK(!engine::Context(by_name).info().name.empty());
  engine::ContextOptions missing;
  missing.device = "no-such-device-xyz";
  try {
    engine::Context c(missing);
    FAIL("expected NoDeviceError");
  } catch (const engine::NoDeviceError& e) {
    CHECK(std::string(e.what()).find("no-such-device-xyz") != std::string::npos);
    CHECK(std::string(e.what()).find("available") != std::string::npos);
  }
  engine::ContextOptions out_of_range;
  out_of_range.device = "999";
  CHECK_THROWS_AS(engine::Context(out_of_range), engine::NoDeviceError);
}
