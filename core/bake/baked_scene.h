// Writes the baked scene as glTF 2.0 (DIR/scene.gltf + scene.bin): the triangles with their
// lightmap UVs as TEXCOORD_1, one primitive per (lightmap page, material), each primitive's
// `extras.lightmap` naming its EXR page (relative path), so the tracer and other tools can
// reuse the bake. Materials keep base colour (textures re-encoded as sRGB PNG), emission
// (KHR_materials_emissive_strength for values over 1), metallic and roughness.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "core/bake/atlas.h"
#include "core/scene/scene.h"

namespace rad {

absl::Status WriteBakedGltf(const Scene& scene, const Atlas& atlas,
                            const std::vector<std::string>& lightmap_files, const std::string& dir);

}  // namespace rad
