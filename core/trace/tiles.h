// The image stage's tile plan, tile assembly and report, shared by the local renderer
// (rad-tracer render) and the service's trace stage (server/planner/trace_stage.cc), so an
// image rendered either way is cut into the same tiles, pasted together the same way and
// reported with the same keys (docs/report.md). No tracer here: the server links this, not
// the ray tracer (worker/trace/tracer.h).
#pragma once

#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/scene/job_spec.h"
#include "core/util/math.h"

namespace rad {

// Counters of one tile or a whole image. Integers only, so sums do not depend on the order
// tiles finish in.
struct TraceStats {
  int64_t samples = 0;             // camera samples (primary rays)
  int64_t reflection_rays = 0;     // specular/glossy rays after the primary hit
  int64_t shadow_rays = 0;         // emitter-area samples for highlights
  int64_t background_samples = 0;  // primary rays that hit nothing (fast path)
  int64_t background_tiles = 0;    // tiles whose pixels cannot see the scene (not traced)
  int64_t untraced_samples = 0;    // samples of those tiles (counted in background_samples)
  int64_t back_face_hits = 0;      // shaded black (docs/design.md, "What a lightmap texel holds")
  int64_t emitter_hits = 0;        // emission + lightmap only, no specular shading
  int64_t glossy_branches = 0;     // first glossy hits that shot trace.glossy_rays rays
  int64_t mirror_bounces = 0;
  int64_t depth_limited = 0;       // specular hits at trace.max_depth (not reflected further)
  int64_t non_finite_samples = 0;  // samples that were NaN/Inf and dropped (should stay 0)
  int64_t primary_back_faces = 0;  // camera samples whose first hit is a back face
  void Add(const TraceStats& o);
  // Every ray actually shot: primary rays outside background tiles, reflection and shadow rays.
  int64_t RaysTraced() const { return samples - untraced_samples + reflection_rays + shadow_rays; }
};

struct TileRect {
  int x0 = 0, y0 = 0, width = 0, height = 0;
};

struct TileResult {
  TileRect rect;
  std::vector<vec3> rgb;        // width * height, row-major, top row first
  std::vector<float> variance;  // variance of each pixel's mean luminance (sample variance / n)
  TraceStats stats;
};

// The tiles of a width x height image: tile_size squares (clipped at the right and bottom
// edges), row by row from the top-left corner. tile_size >= 1.
std::vector<TileRect> PlanTiles(int width, int height, int tile_size);

// Tiles pasted into the image of their bounding rectangle.
struct RenderedImage {
  TileRect rect;                // what the pixels cover
  std::vector<vec3> rgb;        // rect.width * rect.height, top row first
  std::vector<float> variance;  // per pixel, as TileResult::variance
  TraceStats stats;
};
// A black image covering the bounding rectangle of `tiles` (empty for no tiles).
RenderedImage BlankImageFor(const std::vector<TileRect>& tiles);
// Copies the tile's pixels into place and adds its stats. The tile must lie inside image.rect.
void PasteTile(const TileResult& tile, RenderedImage* image);

// Luminance statistics of an image's per-pixel variance: the estimated error of the image.
struct ImageError {
  double rmse = 0;                  // sqrt(mean variance of the pixel means), luminance
  double mean_relative_stderr = 0;  // mean of stderr / mean over pixels brighter than 1e-3 x
                                    // the image mean
};
ImageError EstimateImageError(const std::vector<vec3>& rgb, const std::vector<float>& variance);

// What the camera sees (report.json `view`): the fractions of camera samples that hit nothing
// and that hit a back face first, and a warning for each that reaches its threshold (the image
// is then mostly empty or black, usually a camera outside the scene or behind a wall).
constexpr double kMostlyBackground = 0.9, kMostlyBackFaces = 0.5;
nlohmann::json ViewJson(const TraceStats& stats, const JobSettings& settings);

// The image stage's report sections "rays", "skipped", "view" and "estimated_error"
// (docs/report.md), from the stats and pixels of all tiles.

nlohmann::json TraceResultsJson(const TraceStats& stats, const JobSettings& settings,
                                bool has_specular, bool has_emitters, const std::vector<vec3>& rgb,
                                const std::vector<float>& variance, double render_seconds);
// The settings the image depends on: {"camera", "image", "trace", "seed"}.
nlohmann::json TraceSettingsJson(const JobSettings& settings);

}  // namespace rad
