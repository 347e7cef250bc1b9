// The image stage: primary rays from a pinhole camera, diffuse light from the baked
// lightmaps, Cook-Torrance specular and glossy reflection traced through the octree.
//
// Light-path split (docs/tracer.md): the lightmap carries every path that ends on a diffuse
// surface through diffuse bounces only (L D* D); the tracer adds camera paths through
// specular/glossy reflections (E (S|G)^k) that end on an emitter (its emission, combined
// with area-sampled highlights by multiple importance sampling) or on a lightmapped diffuse
// surface (its Kd * H), and, at glossy hits, the highlights of the punctual lights (one shadow
// ray each: a delta direction no sampled ray can hit; their diffuse light is in the
// lightmap). Rays that hit nothing see the sky (Scene::environment), primary rays as the
// image background. Nothing is counted twice.
//
// Determinism: every pixel draws from its own random stream seeded by (seed, x, y), so a
// tile is a pure function of (scene, lightmaps, settings, tile) and the image is
// bit-identical whatever the tile size, tile order or thread count.
// Thread-safety: RenderTile is const and may run on any number of threads.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "core/bake/lightmap.h"
#include "core/scene/job_spec.h"
#include "core/scene/scene.h"
#include "core/trace/brdf.h"
#include "core/trace/octree.h"
#include "core/trace/tiles.h"

namespace rad {

struct PinholeCamera {
  vec3 position{0.0f}, forward{0, 0, 1}, right{1, 0, 0}, up{0, 1, 0};
  float tan_half_fov = 0.36f, aspect = 1.0f;
  int width = 1, height = 1;
  static PinholeCamera Make(const CameraSettings& c, const ImageSettings& img);
  // Image position (x right, y down, in pixels; top-left corner = (0, 0)).
  Ray Generate(float x, float y) const;
  // Conservative pixel rectangle covering the box (empty, x0 > x1, when the box is entirely
  // behind the camera); false when it cannot be bounded (some corners behind the camera).
  bool ProjectBox(const Aabb& box, float* x0, float* y0, float* x1, float* y1) const;
};

class Tracer {
 public:
  // Takes the scene (with lightmap UVs and pages, as loaded from a bake) and its lightmap.
  static absl::StatusOr<std::unique_ptr<Tracer>> Create(Scene scene, Lightmap lightmap,
                                                        const JobSettings& settings,
                                                        const OctreeOptions& octree,
                                                        int build_threads = 0);

  std::vector<TileRect> Tiles() const;
  TileResult RenderTile(const TileRect& tile) const;

  const Octree& octree() const { return octree_; }
  const Scene& scene() const { return scene_; }
  const JobSettings& settings() const { return settings_; }
  const PinholeCamera& camera() const { return camera_; }
  bool has_specular() const { return has_specular_; }
  int64_t emitter_triangles() const { return static_cast<int64_t>(light_tris_.size()); }

  // Debug view of the octree: surfaces shaded by facing ratio, tinted by the depth of the
  // leaf cell that contains the hit, with the leaf cells' boundaries drawn as dark lines.
  std::vector<vec3> RenderOctreeView() const;

 private:
  Tracer() = default;
  struct PathSample;
  class Rng;
  vec3 Trace(const Ray& ray, int depth, bool branched, Rng& rng, TraceStats& stats, vec3* emitted,
             float* light_pdf) const;
  SurfaceBsdf BsdfAt(uint32_t tri, float b1, float b2) const;
  float LightPdf(uint32_t tri, float dist2, float cos_light) const;
  bool SampleLight(float u0, float u1, float u2, uint32_t* tri, vec3* point) const;

  Scene scene_;
  Lightmap lightmap_;
  JobSettings settings_;
  Octree octree_;
  PinholeCamera camera_;
  std::vector<vec3> normals_;  // geometric, per triangle
  bool sky_ = false;           // the scene's environment sends light
  float scene_scale_ = 1.0f;
  bool has_specular_ = false;
  // Emitters: triangles sampled by power (area x luminance of Ke).
  std::vector<uint32_t> light_tris_;
  std::vector<float> light_cdf_;  // per light_tris_ entry, inclusive, last = 1
  // Per scene triangle: the probability density per unit area with which light sampling
  // picks a point on it (selection probability / area; 0 for non-emitters).
  std::vector<float> light_area_pdf_;
};

// Tiles rendered on `threads` threads (0 = all cores) and assembled into the image of
// their bounding rectangle (the whole image for Tiles(), one tile for render-tile).
// `progress(done, total)` is called after each tile, under a lock.
RenderedImage RenderTiles(const Tracer& tracer, const std::vector<TileRect>& tiles, int threads,
                          const std::function<void(size_t, size_t)>& progress = {});

}  // namespace rad
