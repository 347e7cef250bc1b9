// Hemicube gathering on OpenGL 4.5 (the Gatherer of core/bake/radiosity_solver.h).
//
// Per sample point: the scene is drawn five times (front face N x N, four side half-faces
// N x N/2) into one layer of an RGBA32F array texture (3N x N per hemicube), each surface
// drawn with Ke + Kd * H of the previous pass; back faces write alpha = 1 and no radiance.
// A compute shader multiplies by the Lambert-and-perspective weight map (normalised in double
// so the float weights sum to 1 within 1e-7; the residual is divided out in double) and sums
// each hemicube in double; one readback per batch. Every hemicube renders at the same
// viewport origin in its own layer, so its result is bit-identical whatever batch it is in.
// Depth: reversed Z with an infinite far plane and a float depth buffer; the near plane and the
// offset of the eye along the normal are fixed fractions of the scene's diagonal, so the
// 0.1 mm light gap of the Cornell box is resolved at any scale.
// Culling: triangles are sorted in Morton order into chunks of 128 with bounding boxes; a face
// draws only the chunks that touch its frustum. The hemicube's geometry (faces, projections,
// culling test, weight map, chunks) is GL-free math in core/bake/hemicube.h.
// Transport (options.transport, the bake default): a texel's first gather renders a capture
// hemicube (what each pixel sees) and reduces it on the CPU to a row; every gather of it
// applies its row to the lightmap (core/bake/transport.h, docs/baker.md), the GL calls on this
// thread and the rows on all cores.
// Thread-safety: one thread (the one whose EGL context is current).
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/bake/atlas.h"
#include "core/bake/direct_light.h"
#include "core/bake/hemicube.h"
#include "core/bake/radiosity_solver.h"
#include "core/bake/transport.h"
#include "core/scene/job_spec.h"
#include "core/scene/scene.h"
#include "worker/bake/gl_objects.h"

namespace rad {

struct GlGathererOptions {
  int hemicube_resolution = 64;  // N, even
  int batch_size = 0;            // hemicubes per readback; 0 = DefaultBatchSize (128 MiB)
  // Eye offset along the normal and near plane, as fractions of the scene's diagonal.
  double offset_fraction = 2e-6;
  double near_fraction = 1e-6;
  int albedo_texture_size = 256;  // Kd textures are resampled to this for the gather
  // Direct light from the exact point-to-polygon form factor of every emitter triangle,
  // scaled by the hemicube's visibility of the emitters (visible / unoccluded emitter
  // radiance, per channel). Removes the hemicube's aliasing of small emitters (10% at N = 64
  // for the Cornell light seen from the back wall). Off: plain hemicube. Only used while the
  // scene has at most `max_analytic_emitters` emitting triangles.
  bool analytic_direct = true;
  // Frustum culling of triangle chunks per face; off draws everything (for tests: the result
  // is the same, only slower).
  bool cull = true;
  int max_analytic_emitters = 4096;
  // Transport rows (core/bake/transport.h): the first time a point (an atlas texel) is
  // gathered its hemicube records what each pixel sees, and later gathers of it apply that
  // row to the lightmap without rendering. Rows are kept up to transport_memory_bytes; points
  // whose rows do not fit are captured again at every gather (same values). Off: every gather
  // renders the scene shaded with the lightmap (the values agree to float rounding).
  bool transport = false;
  int64_t transport_memory_bytes = 0;
  // The options a bake's resolved settings ask for (hemicube_resolution, batch_size,
  // transport_memory_mb); the
  // rest at their defaults. Every bake front end builds its gatherer from this.
  static GlGathererOptions ForBake(const BakeSettings& bake);
};

struct GlGathererStats {
  int64_t hemicubes = 0;      // rendered
  int64_t rows_applied = 0;   // gathers answered from a kept row (nothing rendered)
  int64_t rows_kept = 0;      // rows captured and kept
  int64_t rows_not_kept = 0;  // rows captured, over the memory budget (captured again later)
  int64_t transport_bytes = 0, transport_entries = 0;
  int64_t chunks_drawn = 0, chunks_culled = 0;
  int64_t batches = 0;
  bool analytic_direct = false;  // whether the analytic direct term was in use
  bool transport = false;        // whether transport rows were in use (off for >= 256 pages)
};

class GlGatherer final : public Gatherer {
 public:
  // Needs a current GL 4.5 context (EglContext).
  static absl::StatusOr<std::unique_ptr<GlGatherer>> Create(const Scene& scene, const Atlas& atlas,
                                                            const GlGathererOptions& options);
  ~GlGatherer() override = default;

  absl::Status SetLightmap(const Lightmap& h) override;
  absl::Status Gather(const std::vector<GatherPoint>& points,
                      std::vector<GatherValue>* out) override;
  std::string Renderer() const override { return renderer_; }
  bool UnoccludedDirect(const std::vector<GatherPoint>& points, std::vector<vec3>* out) override;
  const GlGathererStats& stats() const { return stats_; }
  int64_t hemicubes_rendered() const override { return stats_.hemicubes; }

 private:
  GlGatherer() = default;
  // Set-up steps of Create, in order.
  void UploadGeometry(const Scene& scene, const Atlas& atlas);
  void UploadMaterials(const Scene& scene);
  void UploadWeights();
  void CreateTargets();
  absl::Status CompilePrograms();
  // Renders hemicubes at points[which[base .. base + count)] into the batch's layers and
  // reduces them: results holds 12 doubles per hemicube (reduce shader). capture: the scene
  // half records what each pixel sees (item_buf_, albedo_buf_) instead of Kd * H.
  void RenderBatch(const std::vector<GatherPoint>& points, const std::vector<size_t>& which,
                   size_t base, int count, bool capture, std::vector<double>* results);
  // The direct term of a hemicube from its reduction (exact form factors x visibility).
  vec3 DirectTerm(const GatherPoint& p, const double* r) const;
  absl::Status GatherTransport(const std::vector<GatherPoint>& points,
                               std::vector<GatherValue>* out);
  // The row of hemicube k of the last captured batch (from item_buf_ / albedo_buf_).
  void BuildRow(int k, TransportRowBuilder* builder) const;
  // f(i[, thread]) for i in [0, n) on the row builders' threads (one call per i).
  void ParallelFor(size_t n, const std::function<void(size_t, int)>& f) const;
  void ParallelFor(size_t n, const std::function<void(size_t)>& f) const;
  // The vertex ranges of the chunks of `face` that survive culling (merged where adjacent).
  void VisibleRanges(const vec3& eye, const HemicubeFace& face, std::vector<GLint>* firsts,
                     std::vector<GLsizei>* counts);

  GlGathererOptions opt_;
  std::string renderer_;
  float offset_ = 0, near_ = 0;
  TriangleChunks chunks_;  // Morton-ordered triangles in culling chunks (core/bake/hemicube.h)
  std::unique_ptr<AnalyticDirectLight> direct_;
  int emitter_first_ = 0, emitter_count_ = 0;  // vertex range of the emitter-only pass
  double weight_sum_ = 1.0;                    // double sum of the float weights
  int lm_width_ = 0, lm_height_ = 0, lm_pages_ = 0;
  gl::VertexArray vao_;
  gl::Buffer vbo_, material_ssbo_, result_ssbo_;
  gl::Texture albedo_tex_, h_tex_, weight_tex_, color_tex_, emit_tex_, depth_tex_;
  gl::Framebuffer fbo_;
  gl::Program draw_prog_, reduce_prog_;
  int loc_mat_ = -1, loc_eye_ = -1, loc_emitters_only_ = -1, loc_capture_ = -1;
  // Transport (opt_.transport).
  bool transport_ = false;
  size_t atlas_texels_ = 0;
  std::unique_ptr<TransportStore> store_;
  std::vector<std::unique_ptr<TransportRowBuilder>> builders_;  // one per thread
  Lightmap lightmap_;                                           // the previous pass, on the CPU
  gl::Texture albedo_out_tex_;                // capture: the albedo each pixel sees
  std::vector<float> item_buf_, albedo_buf_;  // capture readbacks, one batch
  std::vector<float> weights_;                // the normalised weight map (3N x N)
  bool textured_ = false;                     // some material has an albedo texture
  std::vector<vec3> mat_kd_;
  std::vector<uint8_t> mat_textured_;
  GlGathererStats stats_;
};

}  // namespace rad
