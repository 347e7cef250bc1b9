// Loading and validating scenes: OBJ/MTL (tinyobjloader) and glTF 2.0 (tinygltf, .gltf/.glb).
// Geometry is validated here, not trusted to the parsers: non-finite or overflowing
// coordinates and out-of-range indices are errors that name the file and line (OBJ) or the
// element (glTF); degenerate triangles are dropped and counted; a scene with nothing left,
// a missing material library or texture, or one over the limits is an error.
#pragma once

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "core/scene.h"

namespace rad {

struct SceneLimits {
  // Largest scene file (and each texture file), bytes. Default 2 GiB.
  uint64_t max_file_bytes = 2ull << 30;
  // Most triangles after triangulation. Default 50 M.
  uint64_t max_triangles = 50'000'000;
  // Largest |coordinate| after transforms, world units. Beyond it float products overflow or
  // lose all precision. Default 1e15.
  double max_abs_coordinate = 1e15;
  // Most texels in one texture. Default 256 Mpixel.
  uint64_t max_texture_pixels = 256ull << 20;
};

absl::StatusOr<Scene> LoadScene(const std::string& path, const SceneLimits& limits = {});

}  // namespace rad
