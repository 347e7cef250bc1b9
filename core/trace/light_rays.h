// Shadow rays towards punctual lights (core/scene/light.h), for the baker's direct term and
// the tracer's highlights alike: from a surface point's offset origin (OffsetRayOrigin) to a
// point or spot light's position, or towards a directional light without end.
#pragma once

#include "core/scene/light.h"
#include "core/trace/octree.h"
#include "core/trace/ray.h"

namespace rad {

// Whether nothing lies between `origin` (offset from a surface point p) and the light; `a` is
// ArriveAt(light, p).
inline bool LightVisible(const Octree& octree, const PunctualLight& light, const LightArrival& a,
                         const vec3& origin) {
  if (light.type == PunctualLight::Type::kDirectional)
    return !octree.Occluded(Ray{origin, vec3(a.to_light)});
  return !octree.Occluded(Ray{origin, vec3(light.position) - origin, 1.0f});
}

}  // namespace rad
