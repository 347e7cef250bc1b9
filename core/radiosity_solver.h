// The radiosity solve, pass by pass, independent of how hemicubes are rendered: the GL baker
// (worker/bake) implements Gatherer; tests may implement it analytically.
//
// Pass k (Jacobi): every texel gathers H from the scene drawn with Ke + Kd * H_{k-1}, so a
// pass reads only the previous pass and its result does not depend on task order or sharding.
// Adaptive sampling: texels on a coarse grid (bake.adaptive_step) are gathered first; texels
// between gathered ones of the same chart are interpolated where those agree within
// bake.interpolation_threshold (relative, per channel), gathered otherwise; then the next finer
// level, down to single texels.
// Convergence: the increment d_k = H_k - H_{k-1} falls by a ratio r (measured per channel,
// clamped to the largest albedo, which bounds it); the remaining error of H_k is estimated as
// |d_k| r/(1-r) (relative L1). Every second pass the clamped tail d_k r/(1-r) is added
// (extrapolation), which is exact for uniform decay (the furnace) and never overshoots there.
// Skips: no emitters at all (no gather); texels whose hemicube sees mostly back faces in pass 1
// are inside geometry (marked invalid, filled from neighbours, never gathered again); from
// pass 3 texels whose neighbourhood changed by under tolerance/10 in the last pass keep their
// value.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/atlas.h"
#include "core/job_spec.h"
#include "core/lightmap.h"
#include "core/scene.h"

namespace rad {

struct GatherPoint {
  vec3 position{0.0f};  // on the surface (the gatherer applies its own offset along the normal)
  vec3 normal{0.0f};    // unit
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
};

struct PassStats {
  int pass = 0;
  double residual = 0;          // L1(d_k) / L1(H_k), all channels
  double estimated_error = 0;   // estimated relative L1 error remaining after this pass
  vec3 ratio{0.0f};             // decay ratio used for the estimate, per channel
  bool ratio_measured = false;  // false: the albedo bound was used
  bool extrapolated = false;
  int64_t gathered = 0, interpolated = 0, skipped_converged = 0, skipped_invalid = 0;
  double seconds = 0;
};

struct SolveOptions {
  // Split every gather list into this many contiguous parts, gathered one after another
  // (the service shards the same way across workers); results do not change.
  int shards = 1;
  std::function<void(const PassStats&)> on_pass;  // progress, after every pass
};

struct SolveResult {
  std::vector<vec3> h;          // per atlas texel
  std::vector<uint8_t> valid;   // 0 = inside geometry (filled from neighbours)
  Lightmap lightmap;            // filled and dilated pages
  std::vector<PassStats> passes;
  std::string stop_reason;      // "tolerance", "max_passes", "no_emitters", "no_emitter_reachable"
  int64_t invalid_texels = 0;
  int64_t total_gathered = 0, total_interpolated = 0, total_skipped = 0;
};

absl::StatusOr<SolveResult> SolveRadiosity(const Scene& scene, const Atlas& atlas,
                                           const BakeSettings& settings, Gatherer* gatherer,
                                           const SolveOptions& options = {});

}  // namespace rad
