// What rad-baker's scene.gltf carries in the document's extras for the image stage: the
// lightmap page files ("lightmaps": names relative to scene.gltf) and the bake's sky
// ("environment": {"radiance": [r, g, b], "scale": s} or {"map": "environment.exr",
// "scale": s}, the map next to scene.gltf), so the tracer shows the sky the lightmaps were
// baked with.
#pragma once

#include <string>

#include <tiny_gltf.h>

#include "absl/status/status.h"
#include "core/scene/scene.h"
#include "core/scene/scene_loader.h"

namespace rad::scene_internal {

// Sets scene->environment from extras.environment when there is one (LoadEnvironment, with
// the map relative to the glTF file) and scene->lightmap_files from extras.lightmaps.
// INVALID_ARGUMENT names the extra for a malformed entry (a lightmap name that is absolute or
// leaves the directory included).
absl::Status ReadBakedExtras(const tinygltf::Model& model, const std::string& path,
                             const SceneLimits& limits, Scene* scene);

}  // namespace rad::scene_internal
