#include "core/scene/gltf_texture_transform.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace rad::scene_internal {
namespace {

absl::Status Bad(const std::string& where, const char* field, const char* what) {
  return absl::InvalidArgumentError(
      absl::StrCat(where, ".extensions.KHR_texture_transform.", field, ": ", what));
}

// A finite number, or an error naming the field.
absl::StatusOr<double> Number(const tinygltf::Value& v, const std::string& where,
                              const char* field) {
  if (!v.IsNumber() || !std::isfinite(v.GetNumberAsDouble()))
    return Bad(where, field, "must be a finite number");
  return v.GetNumberAsDouble();
}

absl::StatusOr<glm::dvec2> Pair(const tinygltf::Value& v, const std::string& where,
                                const char* field) {
  if (!v.IsArray() || v.ArrayLen() != 2) return Bad(where, field, "must be 2 numbers");
  glm::dvec2 out;
  for (int k = 0; k < 2; ++k) {
    auto x = Number(v.Get(k), where, field);
    if (!x.ok()) return x.status();
    out[k] = *x;
  }
  return out;
}

}  // namespace

absl::StatusOr<UvTransform> ReadTextureTransform(const tinygltf::ExtensionMap& extensions,
                                                 const std::string& where) {
  UvTransform t;
  auto it = extensions.find("KHR_texture_transform");
  if (it == extensions.end()) return t;
  const tinygltf::Value& e = it->second;
  if (!e.IsObject()) return Bad(where, "", "must be an object");
  glm::dvec2 offset(0.0), scale(1.0);
  double rotation = 0;
  if (e.Has("offset")) {
    auto o = Pair(e.Get("offset"), where, "offset");
    if (!o.ok()) return o.status();
    offset = *o;
  }
  if (e.Has("scale")) {
    auto s = Pair(e.Get("scale"), where, "scale");
    if (!s.ok()) return s.status();
    scale = *s;
  }
  if (e.Has("rotation")) {
    auto r = Number(e.Get("rotation"), where, "rotation");
    if (!r.ok()) return r.status();
    rotation = *r;
  }
  if (e.Has("texCoord")) {
    const tinygltf::Value& c = e.Get("texCoord");
    if (!c.IsInt() || c.GetNumberAsInt() < 0)
      return Bad(where, "texCoord", "must be an integer >= 0");
    t.tex_coord = c.GetNumberAsInt();
  }
  // The extension's matrices (column-major here): translation * rotation * scale, rotation
  // counter-clockwise in uv space as the extension defines it.
  const double c = std::cos(rotation), s = std::sin(rotation);
  const glm::dmat3 translate(1, 0, 0, 0, 1, 0, offset.x, offset.y, 1);
  const glm::dmat3 rotate(c, -s, 0, s, c, 0, 0, 0, 1);
  const glm::dmat3 scaling(scale.x, 0, 0, 0, scale.y, 0, 0, 0, 1);
  t.m = translate * rotate * scaling;
  return t;
}

}  // namespace rad::scene_internal
