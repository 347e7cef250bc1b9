// glTF KHR_lights_punctual: the file's lights (extensions.KHR_lights_punctual.lights) checked
// once, and placed by the nodes that reference them (node.extensions.KHR_lights_punctual.light):
// the node's origin is a point or spot light's position, its -Z the way a spot or directional
// light shines; the node's scale does not change a light (the extension's rule).
#pragma once

#include <optional>
#include <string>

#include <tiny_gltf.h>

#include "absl/status/statusor.h"
#include "core/scene/light.h"

namespace rad::scene_internal {

// Every light of the file: a known type, finite non-negative intensity, a colour of 3 finite
// non-negative numbers, range > 0 when given, 0 <= innerConeAngle < outerConeAngle <= pi/2.
// INVALID_ARGUMENT names the element (extensions.KHR_lights_punctual.lights[2].intensity).
absl::Status CheckLights(const tinygltf::Model& model, const std::string& path);

// The light nodes[node_index] references, placed by `world`; nullopt when it references none.
// INVALID_ARGUMENT for an index that does not exist or a transform that is not finite.
absl::StatusOr<std::optional<PunctualLight>> LightOfNode(const tinygltf::Model& model,
                                                         int node_index, const glm::dmat4& world,
                                                         const std::string& path);

}  // namespace rad::scene_internal
