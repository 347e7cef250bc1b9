// Lightmap pages: per-texel H (cosine-weighted mean incident radiance, docs/design.md) laid out on
// the atlas pages, with invalid texels filled from valid neighbours of the same chart and the
// padding around every chart dilated, so bilinear lookups never read unlit texels.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/bake/atlas.h"

namespace rad {

struct Lightmap {
  int width = 0, height = 0, pages = 0;
  std::vector<vec3> texels;  // pages * height * width, row 0 first

  vec3& At(int page, int x, int y) {
    return texels[(static_cast<size_t>(page) * height + y) * width + x];
  }
  const vec3& At(int page, int x, int y) const {
    return texels[(static_cast<size_t>(page) * height + y) * width + x];
  }
  // Bilinear, clamped to the page edge; uv in [0, 1] page coordinates (as atlas uv1).
  vec3 Sample(int page, vec2 uv) const;
};

// Builds pages from per-texel values (atlas.texels order). Texels with valid[i] == false are
// filled from the mean of valid 8-neighbours in the same chart (repeatedly, outwards); then
// `atlas.padding` rings of dilation fill the empty texels around every chart.
Lightmap BuildLightmap(const Atlas& atlas, const std::vector<vec3>& values,
                       const std::vector<uint8_t>& valid);

// One linear float RGB OpenEXR file per page: DIR/page_000.exr, ... Returns the file names.
absl::StatusOr<std::vector<std::string>> WriteLightmapExr(const Lightmap& lm,
                                                          const std::string& dir);
absl::StatusOr<Lightmap> ReadLightmapExr(const std::vector<std::string>& files);

}  // namespace rad
