// Hemicube gathering on OpenGL 4.5 (the Gatherer of core/bake/radiosity_solver.h).
//
// A batch of hemicubes renders in one multi-draw per face viewport: every hemicube has its own
// layer of a layered framebuffer (3N x 2N in shade mode: the front face N x N and four side
// half-faces N x N/2 in the lower half, the emitters alone in the upper half; the capture draws
// the emitters alone into their own 3N x N targets), every (hemicube, face) is a
// slot (projection, eye, layer) the vertex shader reads as per-instance attributes, and the
// draw list names, per slot, the triangles that survive culling, the hidden test
// (core/bake/gather_cull.h) and the pixel test (core/bake/hemicube.h: those covering no pixel
// centre draw nothing), from a per-batch index stream. Every hemicube renders at the same
// viewport origins in its own layer, so its pixels are bit-identical whatever batch it is in
// (sharding gives the same lightmaps). One readback per batch. The draw list of the next batch is
// planned on other threads while the GL thread draws the current one.
//
// Two modes:
// - Transport (options.transport, the bake default): a texel's first gather captures what
//   each pixel sees (R32UI code: material, page, back face; RG32F lightmap uv; RGBA32F albedo
//   for textured scenes) and the CPU reduces it, on all cores, to the direct term and a row
//   (core/bake/transport.h); every gather of a kept row applies it to the lightmap without
//   rendering (docs/baker.md).
// - Shade (transport off): every surface is drawn with Ke + Kd * H of the previous pass into
//   RGBA32F targets; a compute shader multiplies by the Lambert-and-perspective weight map
//   (normalised in double so the float weights sum to 1 within 1e-7; the residual is divided
//   out in double) and sums each hemicube in double.
// Back faces are counted (the inside of geometry) and bring no light. Pixels that see no
// geometry see the sky (core/scene/environment.h): in capture, the row's sky sum of weight x
// the sky's basis in the pixel's direction; in shade mode, the background cleared to a
// uniform sky's radiance (an environment map needs transport rows).
// Depth: reversed Z with an infinite far plane and a float depth buffer; the near plane and the
// offset of the eye along the normal are fixed fractions of the scene's diagonal, so the
// 0.1 mm light gap of the Cornell box is resolved at any scale.
// Culling and level of detail: triangles are sorted in Morton order into chunks of 64 with
// bounding boxes, the leaves of a tree whose inner nodes carry simplified meshes
// (core/bake/gather_lod.h); a face draws only what touches its frustum, and of that the
// coarsest mesh whose geometric error is at most `lod_pixels` pixels at its distance (the
// full mesh near the sample point). The hemicube's geometry (faces, projections, culling
// test, weight map, chunks) is GL-free math in core/bake/hemicube.h.
// Direct light: exact emitter form factors x the hemicube's visibility of the emitters, plus
// the punctual lights' direct term with shadow rays (core/bake/punctual_direct.h).
// Thread-safety: called from one thread (the one whose EGL context is current); it starts its
// own helpers (planning, row building) and joins them before returning.
#pragma once

#include <array>
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/bake/atlas.h"
#include "core/bake/direct_light.h"
#include "core/bake/gather_lod.h"
#include "core/bake/hemicube.h"
#include "core/bake/punctual_direct.h"
#include "core/bake/radiosity_solver.h"
#include "core/bake/transport.h"
#include "core/scene/job_spec.h"
#include "core/scene/scene.h"
#include "core/util/thread_pool.h"
#include "worker/bake/gl_objects.h"

namespace rad {

struct GlGathererOptions {
  int hemicube_resolution = 64;  // N, even
  int batch_size = 0;  // hemicubes per multi-draw and readback; 0 = DefaultBatchSize (128 MiB)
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
  // Level of detail: the largest geometric error of a simplified mesh the gather draws, in
  // pixels of a hemicube face's centre at the mesh's distance; 0 draws the full geometry.
  float lod_pixels = 0.5f;
  int max_analytic_emitters = 4096;
  // Transport rows (core/bake/transport.h): the first time a point (an atlas texel) is
  // gathered its hemicube records what each pixel sees, and later gathers of it apply that
  // row to the lightmap without rendering. Rows are kept up to transport_memory_bytes; points
  // whose rows do not fit are captured again at every gather (same values). Off: every gather
  // renders the scene shaded with the lightmap (the values agree to float rounding).
  bool transport = false;
  int64_t transport_memory_bytes = 0;
  // Threads that plan a batch's draw lists (selection, hidden and pixel tests), each a share
  // of its hemicubes; the plan is the same for any count. 0: the usable cores.
  int planning_threads = 0;
  // The largest index stream a batch's draws read (bytes): what passed the pixel test. A face
  // planned past it draws its selection as ranges of the static index buffer instead (the
  // same pixels, more triangles submitted). Held up to four times (the shares, the plan being
  // drawn and the next, the GL buffer). 0: 32 MiB.
  int64_t index_stream_bytes = 0;
  // The options a bake's resolved settings ask for (hemicube_resolution, batch_size,
  // transport_memory_mb, lod_pixels); the rest at their defaults. Every bake front end builds its
  // gatherer from this.
  static GlGathererOptions ForBake(const BakeSettings& bake);
};

struct GlGathererStats {
  int64_t hemicubes = 0;      // rendered
  int64_t rows_applied = 0;   // gathers answered from a kept row (nothing rendered)
  int64_t rows_kept = 0;      // rows captured and kept
  int64_t rows_not_kept = 0;  // rows captured, over the memory budget (captured again later)
  int64_t transport_bytes = 0, transport_entries = 0;
  int64_t chunks_drawn = 0, chunks_culled = 0;  // leaves (of 64 triangles), per face
  int64_t chunks_coarse = 0;                    // leaves stood for by a simplified mesh, per face
  int64_t triangles_drawn = 0;  // per face, full and simplified (the emitter pass not counted)
  // Per face, of the meshes selected, triangles not drawn: outside the face by their cull
  // group's box, or hidden from the eye (core/bake/gather_cull.h).
  int64_t triangles_hidden = 0;
  int64_t triangles_no_pixel = 0;  // per face, selected and visible but covering no pixel centre
  int64_t lod_triangles = 0;       // in the level-of-detail tree's simplified meshes
  int64_t batches = 0;
  // Captures: wall time in all (GL and CPU overlap: the GL thread draws a batch while the
  // cores build the rows of the previous one), of the GL thread's draws and readbacks, and
  // of the row building (reductions, rows, keeping).
  double capture_seconds = 0, capture_gl_seconds = 0, capture_row_seconds = 0;
  // Planning the batches' draw lists (selection, hidden and pixel tests; overlaps the drawing).
  double plan_seconds = 0;
  bool analytic_direct = false;   // whether the analytic direct term was in use
  bool transport = false;         // whether transport rows were in use (off over 2^30 page texels)
  int64_t light_shadow_rays = 0;  // towards punctual lights (visibility is kept per texel)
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
  bool ExactDirect(const std::vector<GatherPoint>& points, std::vector<vec3>* out) override;
  const GlGathererStats& stats() const { return stats_; }
  int64_t hemicubes_rendered() const override { return stats_.hemicubes; }
  // Relight (transport mode): `scene` is the one the gatherer was made for with other
  // materials, its TransportKey unchanged (untextured Kd and any Ke may differ). Kept rows
  // apply with the new Kd and Ke from now on and captures use them; the direct term follows
  // the new Ke. Nothing is rendered or uploaded (the capture draws codes, not colours; the
  // albedo of textured materials is in the key). The punctual lights become the scene's (their
  // kept visibility is reused where they did not move). FAILED_PRECONDITION without transport, when
  // a material changed whether it emits, is black or is textured, or a textured one its Kd.
  absl::Status Relight(const Scene& scene);

 private:
  GlGatherer() = default;
  // One (hemicube, face) of a batch: a row of the per-instance vertex attributes UploadGeometry
  // declares (m at locations 7..10, eye at 11, info at 12).
  struct Slot {
    glm::mat4 m;
    glm::vec4 eye;
    int32_t info[4];  // layer (the hemicube in the batch), emitters_only, 0, 0
  };
  // Viewports of a layer: the five faces of the scene, then the same faces of the emitters.
  static constexpr int kViewports = 10;
  // Set-up steps of Create, in order (gl_gatherer_setup.cc).
  void UploadGeometry(const Scene& scene, const Atlas& atlas);
  void UploadMaterials(const Scene& scene);
  void UploadWeights();
  void CreateTargets();
  absl::Status CompilePrograms();
  struct DrawCommand {  // DrawElementsIndirectCommand
    GLuint count, instance_count, first_index;
    GLint base_vertex;
    GLuint base_instance;
  };
  // What a batch draws: its slots, its index stream (in the element buffer after the static
  // indices), and its draws sorted by viewport (those of viewport v are
  // commands[first_command[v] .. first_command[v + 1]), in indices of the element buffer).
  struct BatchPlan {
    std::vector<Slot> slots;
    std::vector<uint32_t> indices;
    std::vector<DrawCommand> commands;
    std::array<size_t, kViewports + 1> first_command{};
    int count = 0;  // hemicubes
  };
  // What the planning counts (GlGathererStats' fields of the same names).
  struct PlanCounts {
    int64_t chunks_drawn = 0, chunks_culled = 0, chunks_coarse = 0;
    int64_t triangles_drawn = 0, triangles_hidden = 0, triangles_no_pixel = 0;
  };
  // One planning thread's share of a batch (consecutive hemicubes) and its scratch; its slots
  // and stream are numbered from 0 and renumbered when the shares are joined.
  struct PlanPart {
    struct Draw {
      DrawCommand command;
      bool streamed;  // first_index in the share's stream (else in the static indices)
    };
    LodSelection selection;
    std::unique_ptr<HiddenGeometry> hidden;  // per hemicube memo over lod_.cull
    std::vector<Slot> slots;
    std::vector<uint32_t> indices;
    size_t stream_limit = 0;  // indices; past it, faces draw static ranges
    std::array<std::vector<Draw>, kViewports> by_viewport;
    PlanCounts counts;
  };
  // The selection (no GL): what the hemicubes at points[which[base .. base + count)] draw,
  // layer k for the k-th, planned by parts_ on as many threads, joined in hemicube order (the
  // plan does not depend on how many). One plan at a time.
  void PlanBatch(const std::vector<GatherPoint>& points, const std::vector<size_t>& which,
                 size_t base, int count, BatchPlan* plan);
  // Hemicubes [begin, end) of that batch into `part`.
  void PlanShare(const std::vector<GatherPoint>& points, const std::vector<size_t>& which,
                 size_t base, int begin, int end, PlanPart* part);
  // The static indices and `stream` after them in elements_ (grown as needed), bound to vao_.
  void UploadStream(const std::vector<uint32_t>& stream);
  // Draws a planned batch into the layers of the capture or the shade framebuffer (cleared
  // first), one multi-draw per viewport.
  void DrawBatch(const BatchPlan& plan, bool capture, int targets = 0);
  // draw(base, count, plan) on this (the GL) thread for each batch of points[which[...]], in
  // order, while other threads plan the next batch (PlanBatch).
  void ForEachBatch(const std::vector<GatherPoint>& points, const std::vector<size_t>& which,
                    const std::function<void(size_t base, int count, const BatchPlan&)>& draw);
  // Shade mode: reduces the drawn batch; results: 12 doubles per hemicube (reduce shader).
  void ReduceBatch(int count, std::vector<double>* results);
  // A captured batch as read back, layer by layer: the scene's codes, lookup corners and
  // fractions and albedo, and the codes of the emitters alone.
  struct CaptureBuffers {
    std::vector<uint32_t> code, corner;  // code: R32UI codes (code_bytes_ 4)
    std::vector<uint16_t> code16;        // R16UI codes (code_bytes_ 2)
    std::vector<uint8_t> code8;          // R8UI codes (code_bytes_ 1)
    // The emitters' codes, in the same format (emitter_half_).
    std::vector<uint32_t> emitter_code;
    std::vector<uint16_t> emitter_code16;
    std::vector<uint8_t> emitter_code8;
    std::vector<float> fraction, albedo;
  };
  // Capture mode: reads the batch drawn into capture_targets_[targets] back.
  void ReadCapture(int count, int targets, CaptureBuffers* buffers);
  // Capture mode: a batch read back, points[which[base .. base + count)] in capture_buffers_
  // and capture_rows_[slot], and when it was handed to the cores.
  struct CapturedBatch {
    size_t base;
    int count, slot;
    std::chrono::steady_clock::time_point submitted;
  };
  // Keeps the batch's built rows that fit (which is decided in point order, batch after
  // batch) and counts them: one thread at a time, batches in order (GatherTransport).
  // `busy_until`: when the batch before was kept (capture_row_seconds counts the wall time
  // the cores had rows in hand once).
  void KeepRows(const std::vector<GatherPoint>& points, const std::vector<size_t>& which,
                const CapturedBatch& batch, std::chrono::steady_clock::time_point* busy_until);
  absl::Status GatherShaded(const std::vector<GatherPoint>& points, std::vector<GatherValue>* out);
  absl::Status GatherTransport(const std::vector<GatherPoint>& points,
                               std::vector<GatherValue>* out);
  // Hemicube k of a capture (at `point`) into `builder`: its entries, back faces, emitter
  // weights (both halves) and exact emitter form factors, in pixel order.
  void BuildRow(const CaptureBuffers& buffers, int k, const GatherPoint& point,
                TransportRowBuilder* builder) const;
  template <typename Code>  // uint8_t, uint16_t or uint32_t (code_bytes_)
  void BuildRowOf(const Code* codes, const Code* emitter_codes, const CaptureBuffers& buffers,
                  int k, const GatherPoint& point, TransportRowBuilder* builder) const;
  // f(i[, thread]) for i in [0, n) on the row builders' threads (one call per i); waits.
  void ParallelFor(size_t n, const std::function<void(size_t, int)>& f) const;
  void ParallelFor(size_t n, const std::function<void(size_t)>& f) const;
  // Appends to `part`, for `slot`, what `face` draws (what survives culling, the hidden test
  // and the pixel test, at its level of detail) as one draw of viewport `face_index`; false
  // when nothing does.
  bool AddVisibleDraws(const vec3& eye, const HemicubeFace& face, int face_index,
                       const glm::mat4& m, GLuint slot, PlanPart* part);

  GlGathererOptions opt_;
  std::string renderer_;
  float offset_ = 0, near_ = 0;
  GatherLod lod_;                    // Morton-ordered chunks and simplified meshes (gather_lod.h)
  std::vector<PlanPart> parts_;      // one per planning thread
  BatchPlan plans_[2];               // the batch being drawn and the next
  std::vector<int32_t> texel_part_;  // atlas texel -> closed part of its triangle, or -1
  std::unique_ptr<AnalyticDirectLight> direct_;
  std::unique_ptr<PunctualDirect> lights_;     // null without punctual lights
  Environment env_;                            // the sky: rows' sky sums, shade mode's clear
  int emitter_first_ = 0, emitter_count_ = 0;  // index range of the emitter-only pass
  // The emitters alone are drawn (the upper half of each layer in shade mode, their own
  // targets in capture mode): there are emitters and the analytic direct term is in use.
  // Decides the draw list and the capture's readback.
  bool emitter_half_ = false;
  // The emitting triangles have one material: the capture draws them alone without a depth
  // buffer, back faces culled (every pixel they cover gets the same code).
  bool one_emitter_material_ = false;
  double weight_sum_ = 1.0;  // double sum of the float weights
  int lm_width_ = 0, lm_height_ = 0, lm_pages_ = 0;
  int page_width_ = 1, page_height_ = 1;  // the atlas pages' size (the capture shader's)
  gl::VertexArray vao_;
  gl::Buffer vbo_, material_ssbo_, result_ssbo_, slot_buffer_, indirect_;
  size_t slot_capacity_ = 0, command_capacity_ = 0;
  // The corners' vertices in GatherLod's triangle numbering, then the emitters' (the static
  // indices), and the element buffer: the static indices, then room for a batch's stream.
  std::vector<uint32_t> index_;
  gl::Buffer elements_;
  size_t stream_capacity_ = 0;  // indices
  gl::Texture albedo_tex_, h_tex_, weight_tex_, depth_tex_;
  gl::Texture color_tex_, emit_tex_;  // shade targets
  // Capture targets, two sets: the GL draws a batch into one while the other is read back.
  struct CaptureTargets {
    gl::Texture depth, fraction, code, corner, albedo;
    gl::Framebuffer fbo;
    // The emitters alone: their codes, and a depth buffer where they have several materials.
    gl::Texture emitter_code, emitter_depth;
    gl::Framebuffer emitter_fbo;
  };
  CaptureTargets capture_targets_[2];
  gl::Framebuffer shade_fbo_;
  gl::Program shade_prog_, capture_prog_, reduce_prog_;
  // Transport (opt_.transport).
  bool transport_ = false;
  // The bytes of the capture's codes: 1 (R8UI, fewer than 2^8 - 2 materials: a quarter of
  // the bytes to clear, write and read back, and llvmpipe clears 8-bit targets with memset,
  // 16-bit ones a pixel at a time), 2 (R16UI, fewer than 2^16 - 2), else 4 (R32UI).
  int code_bytes_ = 4;
  size_t atlas_texels_ = 0;
  std::unique_ptr<TransportStore> store_;
  std::vector<std::unique_ptr<TransportRowBuilder>> builders_;  // one per pool thread
  Lightmap lightmap_;                                           // the previous pass, on the CPU
  // Two batches in flight (GatherTransport's slots): one read back while the pool builds or
  // keeps the other's rows.
  CaptureBuffers capture_buffers_[2];
  std::vector<TransportRow> capture_rows_[2];  // their rows, capacity reused
  std::vector<float> weights_;                 // the weight map (3N x N), float
  std::vector<double> unit_weights_;           // weights_[p] / weight_sum_ (capture rows)
  bool textured_ = false;                      // some material has an albedo texture
  bool masked_ = false;  // some material is alpha-masked or double-sided (shaders may discard)
  // Per material, what rows depend on (TransportKey), as bits of one byte: emits, Kd is
  // black, is textured (0: a plain scalar sample, the common case).
  static constexpr uint8_t kMatEmissive = 1, kMatBlack = 2, kMatTextured = 4;
  static uint8_t MatKind(const Material& m) {
    return (m.Emissive() ? kMatEmissive : 0) | (m.kd == vec3(0.0f) ? kMatBlack : 0) |
           (m.kd_texture >= 0 ? kMatTextured : 0);
  }
  std::vector<uint8_t> mat_kind_;
  GlGathererStats stats_;
  // The row threads, one per core: last, so that it stops before what its threads use goes.
  std::unique_ptr<ThreadPool> pool_;
};

}  // namespace rad
