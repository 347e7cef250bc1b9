// Lightmap atlas: which surface point each lightmap texel stands for.
//
// Scenes without lightmap UVs get charts of adjacent near-coplanar triangles (region growing
// over shared edges, normals within `max_chart_angle_deg` of the chart's first triangle),
// projected orthographically onto the chart's plane at `texel_size`, and shelf-packed with
// `padding` texels around each chart onto pages of at most `max_page_size` texels. Scenes with
// TEXCOORD_1 keep their UVs on one page sized to the requested texel density.
//
// Each texel is owned by the triangle covering most of it; its sample point is the centroid
// of the part of the texel inside that triangle, so a texel straddling an edge never samples
// outside its triangle (the "fades to black" edge artefact of the seed).
// Thread-safety: immutable after BuildAtlas.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/scene/scene.h"

namespace rad {

struct AtlasOptions {
  double texel_size = 1.0;             // world units per texel edge, > 0
  int max_page_size = 2048;            // texels per page edge
  int padding = 2;                     // empty texels around each chart, filled by dilation
  double max_chart_angle_deg = 10.0;   // "near-coplanar"
  uint64_t max_texels = 256ull << 20;  // total page texels (resource limit)
};

struct Texel {
  uint32_t page = 0;
  uint32_t x = 0, y = 0;  // texel column/row on the page (row 0 = v in [0, 1/height))
  uint32_t triangle = 0;  // owning triangle
  uint32_t chart = 0;
  vec3 position{0.0f};   // sample point on the triangle
  vec3 normal{0.0f};     // the triangle's geometric normal
  float b1 = 0, b2 = 0;  // barycentrics of the sample point in the owning triangle
  float coverage = 0;    // fraction of the texel's area inside the chart's triangles
};

struct Chart {
  uint32_t page = 0;
  int x0 = 0, y0 = 0, width = 0, height = 0;  // page rectangle, padding included
};

struct Atlas {
  int page_width = 0, page_height = 0, page_count = 0;
  int padding = 2;
  double texel_size = 0;
  std::vector<Texel> texels;      // ordered by page, row, column
  std::vector<int32_t> texel_at;  // page_count * height * width: index into texels or -1
  std::vector<Chart> charts;
  std::vector<vec2> uv1;                // per triangle corner: page uv in [0, 1]
  std::vector<uint32_t> triangle_page;  // per triangle
  int64_t overlapping_texels = 0;       // texels claimed by more than one chart (given UVs only)

  int32_t TexelAt(uint32_t page, int x, int y) const {
    if (x < 0 || y < 0 || x >= page_width || y >= page_height) return -1;
    return texel_at[(static_cast<size_t>(page) * page_height + y) * page_width + x];
  }
};

absl::StatusOr<Atlas> BuildAtlas(const Scene& scene, const AtlasOptions& options);

// Area and centroid of the part of the unit square [x, x+1] x [y, y+1] inside triangle abc
// (2D, any winding). Exposed for tests.
double ClipSquareTriangle(double x, double y, const glm::dvec2& a, const glm::dvec2& b,
                          const glm::dvec2& c, glm::dvec2* centroid);

}  // namespace rad
