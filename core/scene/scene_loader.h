// Loading and validating scenes: OBJ/MTL (tinyobjloader) and glTF 2.0 (tinygltf, .gltf/.glb).
// Geometry is validated here, not trusted to the parsers: non-finite or overflowing
// coordinates and out-of-range indices are errors that name the file and line (OBJ) or the
// element (glTF); degenerate triangles are dropped and counted; a scene with nothing left,
// a missing material library or texture, or one over the limits is an error.
#pragma once

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "core/scene/scene.h"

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
  // Most texels in all the scene's textures together (each decoded texture counts, and costs
  // 12 bytes a texel once decoded). Default 1 Gi (12 GiB); rad-server sets its
  // --max-texture-texels (64 Mi).
  uint64_t max_scene_texture_pixels = 1ull << 30;
  // Most channels in a texture image (RGB and alpha use 4). Default 4.
  int max_texture_channels = 4;
  // Every file the scene references (MTL libraries, textures, glTF buffers and images) must
  // lie inside the scene file's directory: absolute names and ".." are errors. The server
  // and its workers set it (scenes come from clients); local tools allow any reference.
  // Default false.
  bool confine_to_directory = false;
};

// INVALID_ARGUMENT (naming `what`) unless `ref`, a reference found in a scene file, is a
// relative name that stays inside `dir`.
absl::Status CheckConfined(const std::string& dir, const std::string& ref, const std::string& what);

absl::StatusOr<Scene> LoadScene(const std::string& path, const SceneLimits& limits = {});

// The spec's sky into scene->environment: a uniform radiance, or the map file named relative
// to the scene file's directory (confined as every reference is under
// limits.confine_to_directory), decoded under the scene's texture limits. Errors name
// `environment.map` and the file (missing: NOT_FOUND; not an image this project reads, or
// over a limit: INVALID_ARGUMENT / RESOURCE_EXHAUSTED).
absl::Status LoadEnvironment(const EnvironmentSettings& settings, const SceneLimits& limits,
                             Scene* scene);

}  // namespace rad
