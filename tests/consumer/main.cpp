#include <semsuper/shaders/kernel_id.h>
#include <semsuper/tracker/preprocess.h>
#include <cstdio>
#include <vector>

int main() {
  for (const auto& k : semsuper::shaders::embedded_kernels())
    std::printf("kernel %.*s\n", static_cast<int>(k.name.size()), k.name.data());
  semsuper::tracker::CameraIntrinsics cam{100.0f, 200.0f, 2.0f, 1.0f, 5, 3};
  const std::vector<float> depth(15, 0.5f);
  const auto p = semsuper::tracker::depth_to_points_reference(cam, depth, {});
  std::printf("point %.4f %.4f %.4f\n", p[14].x, p[14].y, p[14].z);
  return 0;
}
