// KHR_texture_transform on a glTF textureInfo: uv' = T(offset) R(rotation) S(scale) uv, in
// glTF's texture space (v = 0 at the image's top row, as Scene::uv0). The scene keeps one set
// of texture coordinates per vertex, so the loader applies a material's base-colour transform
// to the TEXCOORD_0 of the primitives using it (gltf_loader.cc).
#pragma once

#include <string>

#include <tiny_gltf.h>

#include "absl/status/statusor.h"
#include "core/util/math.h"

namespace rad::scene_internal {

struct UvTransform {
  glm::dmat3 m{1.0};   // column-major, acting on (u, v, 1)
  int tex_coord = -1;  // the extension's texCoord override, -1 when absent
  // No extension, or one that changes nothing.
  bool Identity() const { return m == glm::dmat3(1.0); }
  vec2 Apply(const vec2& uv) const {
    const glm::dvec3 r = m * glm::dvec3(uv.x, uv.y, 1.0);
    return vec2(static_cast<float>(r.x), static_cast<float>(r.y));
  }
};

// Reads extensions["KHR_texture_transform"] of a textureInfo. Fields that are present must be
// what the extension says (offset and scale: 2 finite numbers, rotation: a finite number in
// radians, texCoord: an integer >= 0); INVALID_ARGUMENT names the field under `where`.
absl::StatusOr<UvTransform> ReadTextureTransform(const tinygltf::ExtensionMap& extensions,
                                                 const std::string& where);

}  // namespace rad::scene_internal
