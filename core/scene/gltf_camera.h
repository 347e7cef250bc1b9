// glTF camera nodes (cameras[], node.camera) as SceneCameras: the node's world transform gives
// the eye (its origin), the view direction (its -Z) and up (its +Y); perspective yfov gives
// the vertical field of view. Orthographic cameras are skipped with a warning.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <tiny_gltf.h>

#include "absl/status/statusor.h"
#include "core/scene/scene.h"

namespace rad::scene_internal {

// The camera of nodes[node_index] (which must have one) placed by `world`; nullopt (and a
// warning) for an orthographic one. INVALID_ARGUMENT names the element: a camera index that
// does not exist, yfov outside (0, pi), a transform that is not finite or collapses the axes.
absl::StatusOr<std::optional<SceneCamera>> CameraOfNode(const tinygltf::Model& model,
                                                        int node_index, const glm::dmat4& world,
                                                        const std::string& path,
                                                        std::vector<std::string>* warnings);

}  // namespace rad::scene_internal
