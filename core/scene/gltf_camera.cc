#include "core/scene/gltf_camera.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace rad::scene_internal {

absl::StatusOr<std::optional<SceneCamera>> CameraOfNode(const tinygltf::Model& model,
                                                        int node_index, const glm::dmat4& world,
                                                        const std::string& path,
                                                        std::vector<std::string>* warnings) {
  const tinygltf::Node& node = model.nodes[node_index];
  const int ci = node.camera;
  if (ci < 0 || ci >= static_cast<int>(model.cameras.size()))
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": nodes[", node_index, "].camera ", ci, " does not exist"));
  const tinygltf::Camera& c = model.cameras[ci];
  if (c.type != "perspective") {
    warnings->push_back(absl::StrCat(path, ": cameras[", ci, "] is ", c.type,
                                     ": only perspective cameras are used, skipped"));
    return std::nullopt;
  }
  const double yfov = c.perspective.yfov;
  if (!(yfov > 0 && yfov < kPi))
    return absl::InvalidArgumentError(absl::StrCat(
        path, ": cameras[", ci, "].perspective.yfov = ", yfov, ": must be in (0, pi) radians"));
  SceneCamera cam;
  cam.name = !c.name.empty()      ? c.name
             : !node.name.empty() ? node.name
                                  : absl::StrCat("cameras[", ci, "]");
  cam.position = dvec3(world * glm::dvec4(0, 0, 0, 1));
  const glm::dmat3 r(world);
  const dvec3 f = r * dvec3(0, 0, -1), u = r * dvec3(0, 1, 0);
  const dvec3 side = glm::cross(f, u);
  const bool finite = std::isfinite(cam.position.x) && std::isfinite(cam.position.y) &&
                      std::isfinite(cam.position.z) && std::isfinite(glm::length(side));
  if (!finite || !(glm::length(side) > 1e-12 * glm::length(f) * glm::length(u)))
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": nodes[", node_index,
                     "]: the camera's transform is not finite or collapses its axes"));
  cam.forward = glm::normalize(f);
  cam.up = glm::normalize(glm::cross(glm::normalize(side), cam.forward));
  cam.vertical_fov_deg = yfov * 180.0 / kPi;
  return cam;
}

}  // namespace rad::scene_internal
