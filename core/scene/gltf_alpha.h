// glTF alphaMode / alphaCutoff and doubleSided as the scene's Material fields
// (core/scene/scene.h): MASK cuts holes where alpha = baseColorFactor.a x the base colour
// texture's alpha is under alphaCutoff (default 0.5); BLEND is read as MASK at 0.5 (said in
// the warnings: no blending, no refraction). A double-sided material's triangles get mirrored
// copies (opposite winding, their own lightmap texels) after the file is read; rad-baker's
// own scene.gltf already holds them and says so (material extras "double_sided_copies"), so
// they are not copied again.
#pragma once

#include <string>
#include <vector>

#include <tiny_gltf.h>

#include "core/scene/scene.h"

namespace rad::scene_internal {

// Sets m's alpha fields (m->kd_texture must be set: it is the alpha texture) and
// double_sided; *needs_copies: the triangles of this material must be mirrored.
void ReadAlphaAndSides(const tinygltf::Material& gm, size_t index, const std::string& path,
                       Material* m, bool* needs_copies, std::vector<std::string>* warnings);

// Appends a mirrored copy of every triangle whose material is in `mirror` (by material
// index): corners 1 and 2 swapped, normals negated, the same texture coordinates and lightmap
// page; returns how many. Lightmap coordinates from the file cannot hold both sides (they
// would overlap), so with copies made they are dropped (the atlas is rebuilt) and a warning
// says so.
int64_t MirrorTwoSided(const std::vector<bool>& mirror, const std::string& path, Scene* scene);

}  // namespace rad::scene_internal
