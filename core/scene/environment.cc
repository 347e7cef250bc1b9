#include "core/scene/environment.h"

#include <algorithm>
#include <cmath>

#include "core/scene/scene.h"

namespace rad {

bool Environment::Active() const {
  if (kind == Kind::kNone || !(scale > 0)) return false;
  if (kind == Kind::kUniform) return radiance.r > 0 || radiance.g > 0 || radiance.b > 0;
  return map != nullptr;
}

vec3 Environment::Factor() const {
  switch (kind) {
    case Kind::kNone:
      return vec3(0.0f);
    case Kind::kUniform:
      return radiance * static_cast<float>(scale);
    case Kind::kMap:
      return vec3(static_cast<float>(scale));
  }
  return vec3(0.0f);
}

vec3 Environment::Basis(const vec3& d) const {
  if (kind != Kind::kMap || map == nullptr) return vec3(1.0f);
  return map->SampleClampedV(EquirectUv(d));
}

vec2 EquirectUv(const vec3& d) {
  const double u = 0.5 + std::atan2(static_cast<double>(d.z), static_cast<double>(d.x)) / (2 * kPi);
  const double v = std::acos(std::clamp(static_cast<double>(d.y), -1.0, 1.0)) / kPi;
  return vec2(static_cast<float>(u), static_cast<float>(v));
}

}  // namespace rad
