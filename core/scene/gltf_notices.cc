#include "core/scene/gltf_notices.h"

#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace rad::scene_internal {

void WarnUnsupported(const tinygltf::Model& model, const std::string& path,
                     std::vector<std::string>* warnings) {
  if (!model.lights.empty()) {
    std::map<std::string, int> by_type;
    for (const tinygltf::Light& l : model.lights) ++by_type[l.type.empty() ? "?" : l.type];
    std::vector<std::string> parts;
    for (const auto& [type, n] : by_type) parts.push_back(absl::StrCat(n, " ", type));
    warnings->push_back(absl::StrCat(
        path, ": extensions.KHR_lights_punctual.lights (", absl::StrJoin(parts, ", "),
        ") are not supported yet and were ignored: only emissive surfaces light the scene"));
  }
  std::vector<std::string> masked, sided;
  for (size_t i = 0; i < model.materials.size(); ++i) {
    const tinygltf::Material& m = model.materials[i];
    const std::string name = m.name.empty() ? absl::StrCat("materials[", i, "]") : m.name;
    if (m.alphaMode == "MASK" || m.alphaMode == "BLEND")
      masked.push_back(absl::StrCat(name, " (", m.alphaMode, ")"));
    if (m.doubleSided) sided.push_back(name);
  }
  if (!masked.empty())
    warnings->push_back(absl::StrCat(
        path, ": alphaMode is not supported yet, drawn opaque: ", absl::StrJoin(masked, ", ")));
  if (!sided.empty())
    warnings->push_back(absl::StrCat(
        path, ": doubleSided is not supported yet, lit and reflecting on the front side only: ",
        absl::StrJoin(sided, ", ")));
}

}  // namespace rad::scene_internal
