// The radiosity solve, pass by pass, independent of how hemicubes are rendered: the GL baker
// (worker/bake) implements Gatherer; tests may implement it analytically.
//
// Pass k (Jacobi): every texel gathers H from the scene drawn with Ke + Kd * H_{k-1}, so a
// pass reads only the previous pass and its result does not depend on task order or sharding.
// Adaptive sampling: texels on a coarse grid (bake.adaptive_step) are gathered first; texels
// between gathered ones of the same chart are interpolated where those agree within
// bake.interpolation_threshold (relative to H, per channel), gathered otherwise; then the next
// finer level, down to single texels. What is compared and interpolated is H minus the
// direct term the gatherer knows exactly per texel (emitters unoccluded, punctual lights with
// their shadows), so the steep but known fall-off of direct light and the lights' hard
// shadows neither force gathers nor get blurred.
// Convergence: the gather contracts by at most the largest albedo rho, so the remaining error
// of H_k is at most |d_k| rho/(1-rho) (d_k = H_k - H_{k-1}, relative L1): the estimate until
// a ratio is measured. After 4 plain passes the two-step ratio mu = |D_k|/|D_{k-2}|
// (D_k = d_k + d_{k-1}; two steps, so the oscillating modes of facing surfaces decay too) is
// clamped to rho^2, the error estimated as |D_k| mu/(1-mu) and that tail added
// (extrapolation); exact for uniform decay (the furnace), shrunk by 1e-5 so it never
// overshoots there. The stop rule uses the estimate; float32 lightmaps put a floor of about
// 2^-23/(1-rho) under it ("precision_floor").
// Skips: no emitters at all (no gather); texels whose hemicube sees mostly back faces in pass 1
// are inside geometry (marked invalid, filled from neighbours, never gathered again); from
// pass 4 lit texels whose neighbourhood changed by under tolerance/10 in each of the last two
// passes keep their value.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/bake/atlas.h"
#include "core/bake/lightmap.h"
#include "core/scene/job_spec.h"
#include "core/scene/scene.h"

namespace rad {

struct GatherPoint {
  vec3 position{0.0f};  // on the surface (the gatherer applies its own offset along the normal)
  vec3 normal{0.0f};    // unit
  // The atlas texel the point samples (the key a gatherer keeps its transport rows by);
  // kNoTexel for points that are not atlas texels (probes, tests).
  uint32_t texel = kNoTexel;
  static constexpr uint32_t kNoTexel = 0xffffffffu;
};

struct GatherValue {
  vec3 h{0.0f};           // cosine-weighted mean incident radiance
  float backface = 0.0f;  // cosine-weighted fraction of the hemisphere showing back faces
};

// Renders hemicubes. Implementations must make each point's result independent of the other
// points in the call (bit-identical whatever the batching).
class Gatherer {
 public:
  virtual ~Gatherer() = default;
  // The H lightmap that the following Gather calls draw the scene with (the previous pass).
  virtual absl::Status SetLightmap(const Lightmap& h) = 0;
  virtual absl::Status Gather(const std::vector<GatherPoint>& points,
                              std::vector<GatherValue>* out) = 0;
  virtual std::string Renderer() const = 0;
  // Optional: the direct term known exactly at each point: every emitter unoccluded (sum of
  // Ke * form factor) plus the punctual lights with their shadows (one ray each). Adaptive
  // sampling interpolates H minus this, which is smooth where H itself has the steep
  // gradients of direct light and the lights' hard shadows; an interpolated texel gets its own
  // exact term back. Returns false if unavailable.
  virtual bool ExactDirect(const std::vector<GatherPoint>& /*points*/, std::vector<vec3>* /*out*/) {
    return false;
  }
  // Hemicubes rendered so far (a gatherer with transport rows renders fewer than it
  // gathers); -1 when it does not count.
  virtual int64_t hemicubes_rendered() const { return -1; }
};

struct PassStats {
  int pass = 0;
  double residual = 0;          // L1(d_k) / L1(H_k), all channels
  double estimated_error = 0;   // estimated relative L1 error remaining after this pass
  vec3 ratio{0.0f};             // decay ratio used for the estimate, per channel
  bool ratio_measured = false;  // false: the albedo bound was used
  bool extrapolated = false;
  int64_t gathered = 0, interpolated = 0, skipped_converged = 0, skipped_invalid = 0;
  int64_t rendered = -1;  // hemicubes rendered for the gathers (-1: the gatherer does not say)
  double seconds = 0;
};

struct SolveOptions {
  // Split every gather list into this many contiguous parts, gathered one after another
  // (the service shards the same way across workers); results do not change.
  int shards = 1;
  std::function<void(const PassStats&)> on_pass;  // progress, after every pass
  // The lightmap as it stands after every pass (benchmarks: error against passes). Costs one
  // extra fill and dilation per pass when set.
  std::function<void(const PassStats&, const Lightmap&)> on_pass_lightmap;
};

struct SolveResult {
  std::vector<vec3> h;         // per atlas texel
  std::vector<uint8_t> valid;  // 0 = inside geometry (filled from neighbours)
  Lightmap lightmap;           // filled and dilated pages
  std::vector<PassStats> passes;
  // "tolerance", "max_passes", "precision_floor", "no_emitters", "no_emitter_reachable"
  std::string stop_reason;
  int64_t invalid_texels = 0;
  int64_t total_gathered = 0, total_interpolated = 0, total_skipped = 0;
  int64_t total_rendered = -1;  // as PassStats::rendered
};

absl::StatusOr<SolveResult> SolveRadiosity(const Scene& scene, const Atlas& atlas,
                                           const BakeSettings& settings, Gatherer* gatherer,
                                           const SolveOptions& options = {});

}  // namespace rad
