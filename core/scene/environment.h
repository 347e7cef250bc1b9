// The sky: light from every direction that no geometry hides (job spec `environment`,
// docs/materials.md "Sky"). Uniform (`radiance`, cd/m²) or an equirectangular map (`map`, a
// linear EXR or HDR image), times `scale`. Hemicube pixels that see no geometry see it, so do
// the tracer's rays that hit nothing and the image background; it counts as an emitter for the
// skip rules.
// Map orientation (glTF axes, +Y up; Blender's after its exporter's axis change): the image's
// top row is straight up, its centre column looks along +X, and u grows towards +Z:
//   u = 0.5 + atan2(d.z, d.x) / (2 pi),  v = acos(d.y) / pi  (v = 0 at the top row).
// Radiance(d) = Basis(d) x Factor(): the Basis is the map's texel (1 for a uniform sky), the
// Factor the uniform radiance or the map's scale, so a relight can change the Factor alone.
// Thread-safety: const access from any number of threads.
#pragma once

#include <memory>
#include <string>

#include "core/util/math.h"

namespace rad {

struct Texture;

// The spec's `environment` (the sky), resolved (core/scene/job_spec.h); LoadEnvironment
// (scene_loader.h) turns it into the scene's Environment, reading the map.
struct EnvironmentSettings {
  enum class Kind { kNone, kUniform, kMap };
  Kind kind = Kind::kNone;
  vec3 radiance{0.0f};  // kUniform: cd/m²
  std::string map;      // kMap: relative to the scene file's directory
  double scale = 1.0;
};

struct Environment {
  enum class Kind { kNone, kUniform, kMap };
  Kind kind = Kind::kNone;
  vec3 radiance{0.0f};   // kUniform: cd/m², linear RGB (before scale)
  std::string map_name;  // kMap: as the spec names it (relative to the scene's directory)
  std::shared_ptr<const Texture> map;  // kMap: the decoded image (linear)
  double scale = 1.0;
  // Whether any light comes from it.
  bool Active() const;
  vec3 Factor() const;
  vec3 Basis(const vec3& unit_direction) const;
  vec3 Radiance(const vec3& unit_direction) const { return Basis(unit_direction) * Factor(); }
};

// The equirectangular texture coordinates of a unit direction (above).
vec2 EquirectUv(const vec3& unit_direction);

}  // namespace rad
