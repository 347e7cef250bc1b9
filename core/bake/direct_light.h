// The exact unoccluded direct term of a scene's emitters at a point: sum over emitting
// triangles of Ke x the point-to-polygon form factor (Baum et al. 1989) of the triangle
// clipped to the receiver's hemisphere, in double (docs/references.md). Used by the GL gatherer
// (to replace the hemicube's aliased view of small emitters) and by the radiosity solve's
// adaptive sampling (core/bake/radiosity_solver.h), on the server as in a local bake, so both
// compute the same values. Evaluate adds the scene's punctual lights with their shadows
// (core/bake/punctual_direct.h: exact per texel, one shadow ray each), so what adaptive
// sampling interpolates holds neither the lights' falloff nor their shadows.
// CPU only; thread-safe after construction (Evaluate's `lights` is the caller's).
#pragma once

#include <vector>

#include "core/bake/punctual_direct.h"
#include "core/bake/radiosity_solver.h"
#include "core/scene/scene.h"
#include "core/util/math.h"

namespace rad {

class AnalyticDirectLight {
 public:
  // Collects the scene's emitting triangles; enabled() is false with more than
  // max_emitters of them (the cost is points x emitters).
  AnalyticDirectLight(const Scene& scene, int max_emitters);
  bool enabled() const { return enabled_; }
  int emitter_count() const { return static_cast<int>(emitters_.size()); }
  vec3 At(const GatherPoint& p) const;
  // The exact unoccluded form factor of every emitting triangle at p (0 where p is behind
  // it), in emitter order; At(p) is the sum of Ke x these.
  void FormFactors(const GatherPoint& p, std::vector<double>* out) const;
  uint32_t emitter_material(int i) const { return emitters_[i].material; }
  // Gatherer::ExactDirect: At(p) (where enabled, with emitters and points x emitters under
  // 2e9) plus the shadowed H of `lights` (the scene's punctual lights; null: none); false
  // (nothing computed) when neither applies.
  bool Evaluate(const std::vector<GatherPoint>& points, PunctualDirect* lights,
                std::vector<vec3>* out) const;

 private:
  struct Emitter {
    dvec3 v[3];
    vec3 ke;
    uint32_t material;
  };
  static double FormFactor(const Emitter& e, const dvec3& p, const dvec3& n);
  std::vector<Emitter> emitters_;
  bool enabled_ = false;
};

}  // namespace rad
