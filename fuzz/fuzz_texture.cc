// libFuzzer: the texture decoder on bytes a client sends (embedded glTF images and texture
// files): only PNG, JPEG, OpenEXR and Radiance HDR readers see them, sizes and channels are
// checked from the header; a texture that decodes holds finite, non-negative texels.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "core/scene/loader_internal.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rad;
  const std::vector<unsigned char> bytes(data, data + size);
  uint64_t texels = 0;
  auto t = scene_internal::DecodeTexture("fuzz", "fuzz.png", &bytes, fuzz::FuzzLimits(), &texels);
  if (!t.ok()) return 0;
  RAD_FUZZ_CHECK(
      t->texels.size() == static_cast<size_t>(t->width) * t->height && texels == t->texels.size(),
      "%dx%d, %zu texels, counted %llu", t->width, t->height, t->texels.size(),
      static_cast<unsigned long long>(texels));
  for (const vec3& c : t->texels)
    RAD_FUZZ_CHECK(std::isfinite(c.x) && c.x >= 0 && std::isfinite(c.y) && c.y >= 0 &&
                       std::isfinite(c.z) && c.z >= 0,
                   "texel (%g, %g, %g)", c.x, c.y, c.z);
  return 0;
}
