// libFuzzer: the JobSpec JSON (what `rad submit --spec` and the server accept): parsed, then
// resolved against a unit scene; a spec that resolves must hold settings in their ranges.
#include <cmath>
#include <cstdint>
#include <string>

#include "core/scene/job_spec.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rad;
  const std::string in(reinterpret_cast<const char*>(data), size);
  auto spec = ParseJobSpecJson(in, "fuzz.json");
  if (!spec.ok()) return 0;
  Aabb bounds;
  bounds.lo = vec3(0.0f);
  bounds.hi = vec3(1.0f);
  auto s = ResolveJobSpec(*spec, bounds);
  if (!s.ok()) return 0;
  RAD_FUZZ_CHECK(s->bake.texel_size > 0 && std::isfinite(s->bake.texel_size), "texel_size %g",
                 s->bake.texel_size);
  RAD_FUZZ_CHECK(s->image.width >= 1 && s->image.height >= 1, "image %dx%d", s->image.width,
                 s->image.height);
  RAD_FUZZ_CHECK(s->trace.tile_size >= 1 && s->trace.tile_size <= 1024, "tile_size %d",
                 s->trace.tile_size);
  (void)SettingsToJson(*s).dump();
  return 0;
}
