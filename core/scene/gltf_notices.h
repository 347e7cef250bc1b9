// What a glTF file asks for that the project does not do yet, said once per load in the
// scene's warnings (the log and report.json), so a dark or odd image has a stated cause:
// KHR_lights_punctual lights (ignored: only emissive surfaces light a scene), alpha masks and
// blending (drawn opaque), double-sided materials (lit and reflecting on their front side
// only).
#pragma once

#include <string>
#include <vector>

#include <tiny_gltf.h>

namespace rad::scene_internal {

void WarnUnsupported(const tinygltf::Model& model, const std::string& path,
                     std::vector<std::string>* warnings);

}  // namespace rad::scene_internal
