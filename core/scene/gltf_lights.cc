#include "core/scene/gltf_lights.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace rad::scene_internal {
namespace {

constexpr char kExtension[] = "KHR_lights_punctual";

std::string Where(const std::string& path, size_t i) {
  return absl::StrCat(path, ": extensions.KHR_lights_punctual.lights[", i, "]");
}

PunctualLight FromGltf(const tinygltf::Light& g, size_t i) {
  PunctualLight l;
  l.type = g.type == "spot"          ? PunctualLight::Type::kSpot
           : g.type == "directional" ? PunctualLight::Type::kDirectional
                                     : PunctualLight::Type::kPoint;
  l.name = g.name.empty() ? absl::StrCat("lights[", i, "]") : g.name;
  if (g.color.size() == 3)
    l.color = vec3(static_cast<float>(g.color[0]), static_cast<float>(g.color[1]),
                   static_cast<float>(g.color[2]));
  l.intensity = g.intensity;
  l.range = g.range;
  l.inner_cone = g.spot.innerConeAngle;
  l.outer_cone = g.spot.outerConeAngle;
  return l;
}

}  // namespace

absl::Status CheckLights(const tinygltf::Model& model, const std::string& path) {
  for (size_t i = 0; i < model.lights.size(); ++i) {
    const tinygltf::Light& g = model.lights[i];
    const std::string at = Where(path, i);
    if (g.type != "point" && g.type != "spot" && g.type != "directional")
      return absl::InvalidArgumentError(absl::StrCat(
          at, ".type \"", g.type, "\": must be \"point\", \"spot\" or \"directional\""));
    if (!(std::isfinite(g.intensity) && g.intensity >= 0))
      return absl::InvalidArgumentError(
          absl::StrCat(at, ".intensity = ", g.intensity,
                       ": must be a finite number >= 0 (candela, or lux for directional)"));
    if (!g.color.empty()) {
      bool ok = g.color.size() == 3;
      for (double c : g.color) ok = ok && std::isfinite(c) && c >= 0;
      if (!ok)
        return absl::InvalidArgumentError(
            absl::StrCat(at, ".color: must be 3 finite numbers >= 0 (linear RGB)"));
    }
    // tinygltf reads an absent range as 0, so 0 means "no range"; below 0 is an error.
    if (!(std::isfinite(g.range) && g.range >= 0))
      return absl::InvalidArgumentError(
          absl::StrCat(at, ".range = ", g.range, ": must be a finite number > 0"));
    if (g.type == "spot") {
      const double in = g.spot.innerConeAngle, out = g.spot.outerConeAngle;
      if (!(std::isfinite(out) && out > 0 && out <= kPi / 2 + 1e-9))
        return absl::InvalidArgumentError(
            absl::StrCat(at, ".spot.outerConeAngle = ", out, ": must be in (0, pi/2] radians"));
      if (!(std::isfinite(in) && in >= 0 && in < out))
        return absl::InvalidArgumentError(absl::StrCat(at, ".spot.innerConeAngle = ", in,
                                                       ": must be in [0, outerConeAngle = ", out,
                                                       ") radians"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<std::optional<PunctualLight>> LightOfNode(const tinygltf::Model& model,
                                                         int node_index, const glm::dmat4& world,
                                                         const std::string& path) {
  const tinygltf::Node& node = model.nodes[node_index];
  auto it = node.extensions.find(kExtension);
  if (it == node.extensions.end()) return std::nullopt;
  const tinygltf::Value& index = it->second.Get("light");
  const std::string at =
      absl::StrCat(path, ": nodes[", node_index, "].extensions.KHR_lights_punctual.light");
  if (!index.IsNumber() || index.GetNumberAsDouble() != std::floor(index.GetNumberAsDouble()) ||
      index.GetNumberAsDouble() < 0 ||
      index.GetNumberAsDouble() >= static_cast<double>(model.lights.size()))
    return absl::InvalidArgumentError(
        absl::StrCat(at, ": not the index of one of the file's ", model.lights.size(), " lights"));
  const size_t li = static_cast<size_t>(index.GetNumberAsDouble());
  PunctualLight l = FromGltf(model.lights[li], li);
  l.position = dvec3(world * glm::dvec4(0, 0, 0, 1));
  const dvec3 axis = glm::dmat3(world) * dvec3(0, 0, -1);
  const double len = glm::length(axis);
  if (!std::isfinite(l.position.x) || !std::isfinite(l.position.y) ||
      !std::isfinite(l.position.z) || !std::isfinite(len) || !(len > 0))
    return absl::InvalidArgumentError(absl::StrCat(
        path, ": nodes[", node_index, "]: the light's transform is not finite or collapses -Z"));
  l.direction = axis / len;
  return l;
}

}  // namespace rad::scene_internal
