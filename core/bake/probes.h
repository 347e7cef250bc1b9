// Probes: the baked light at user-given points (report.json "probes").
#pragma once

#include <optional>
#include <string>

#include "core/bake/atlas.h"
#include "core/bake/lightmap.h"
#include "core/scene/job_spec.h"
#include "core/scene/scene.h"

namespace rad {

struct ProbeResult {
  ProbeSpec spec;
  std::string error;  // non-empty: no surface found, values unset
  vec3 surface_point{0.0f}, surface_normal{0.0f};
  vec3 radiance{0.0f};    // Ke + Kd * H at the surface point
  vec3 irradiance{0.0f};  // pi * H
  uint32_t triangle = 0;
};

// The nearest surface point within `max_distance` whose geometric normal n satisfies
// dot(n, probe.normal) > 0.5; H read bilinearly from the lightmap at its lightmap UV.
ProbeResult EvaluateProbe(const Scene& scene, const Atlas& atlas, const Lightmap& lm,
                          const ProbeSpec& probe, double max_distance);

// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5), returning
// its barycentrics (b1, b2) for b and c.
dvec3 ClosestPointOnTriangle(const dvec3& p, const dvec3& a, const dvec3& b, const dvec3& c,
                             double* b1, double* b2);

}  // namespace rad
