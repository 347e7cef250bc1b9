// The direct light of a scene's punctual lights (core/scene/light.h) at gather points, with
// exact shadows: per point and light, H = E cos(theta) / pi when one shadow ray through an
// octree of the scene (core/trace/octree.h) reaches the light, else 0. Added to every gather
// (hemicube or transport row), so the passes bounce it like any other light, and to the exact
// direct term adaptive sampling subtracts before interpolating (core/bake/direct_light.h), so
// interpolated texels get their own shadows too.
// Visibility is kept per atlas texel and light (1 byte each, up to a budget), so passes after
// the first cast no ray for a texel: only the lights' colour and intensity multiply it then,
// which is what a relight changes. Each point's value depends on that point alone (double
// sums in light order), so results are bit-identical for any batching and thread count.
// Alpha masks' holes let light through; the backs of double-sided triangles are not hit
// (their mirrored copies are).
// Thread-safety: one caller at a time (Add runs its own threads).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "core/bake/radiosity_solver.h"
#include "core/scene/scene.h"
#include "core/trace/octree.h"

namespace rad {

class PunctualDirect {
 public:
  // nullptr when the scene has no punctual light. `atlas_texels` sizes the visibility memo.
  static std::unique_ptr<PunctualDirect> Create(const Scene& scene, size_t atlas_texels,
                                                int64_t memo_bytes = int64_t{256} << 20);
  // out[i].h += the lights' shadowed H at points[i].
  void Add(const std::vector<GatherPoint>& points, std::vector<GatherValue>* out);
  // h[i] += the lights' shadowed H at points[i].
  void Add(const std::vector<GatherPoint>& points, std::vector<vec3>* h);
  // Relight: the same scene with other lights. Kept visibility is reused when the lights'
  // types, positions and directions are unchanged (colour, intensity, range and cones do not
  // change visibility); otherwise it is dropped.
  void SetLights(const std::vector<PunctualLight>& lights);
  int64_t shadow_rays() const { return shadow_rays_; }
  int light_count() const { return static_cast<int>(lights_.size()); }

 private:
  PunctualDirect() = default;
  dvec3 At(const GatherPoint& p, int64_t* rays);
  // at(i) += At(points[i]) on all cores.
  template <typename Value>
  void AddEach(const std::vector<GatherPoint>& points, Value at);
  std::vector<PunctualLight> lights_;
  Octree octree_;
  // What the octree's hit filter reads (alpha masks, double-sided materials): the scene's
  // materials, triangle materials, uv0 and its textures' alpha channels (no colours).
  Scene masks_;
  float scene_scale_ = 1;
  // Per (texel, light): 0 unknown, 1 visible, 2 occluded; empty when over the budget.
  std::vector<uint8_t> memo_;
  size_t atlas_texels_ = 0;
  int64_t memo_bytes_ = 0;
  int64_t shadow_rays_ = 0;
};

}  // namespace rad
