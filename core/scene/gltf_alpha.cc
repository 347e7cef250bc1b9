#include "core/scene/gltf_alpha.h"

#include "absl/strings/str_cat.h"

namespace rad::scene_internal {

void ReadAlphaAndSides(const tinygltf::Material& gm, size_t index, const std::string& path,
                       Material* m, bool* needs_copies, std::vector<std::string>* warnings) {
  const auto& factor = gm.pbrMetallicRoughness.baseColorFactor;
  m->alpha_factor = factor.size() == 4 ? static_cast<float>(factor[3]) : 1.0f;
  if (gm.alphaMode == "MASK") {
    m->alpha_cutoff = static_cast<float>(gm.alphaCutoff);
  } else if (gm.alphaMode == "BLEND") {
    m->alpha_cutoff = 0.5f;
    warnings->push_back(absl::StrCat(path, ": materials[", index, "] (", m->name,
                                     "): alphaMode BLEND is read as MASK at 0.5 (no blending, "
                                     "no refraction)"));
  }
  if (m->Masked()) m->alpha_texture = m->kd_texture;
  m->double_sided = gm.doubleSided;
  const bool copied = gm.extras.IsObject() && gm.extras.Has("double_sided_copies") &&
                      gm.extras.Get("double_sided_copies").IsBool() &&
                      gm.extras.Get("double_sided_copies").Get<bool>();
  if (copied) m->double_sided = true;
  *needs_copies = gm.doubleSided && !copied;
}

int64_t MirrorTwoSided(const std::vector<bool>& mirror, const std::string& path, Scene* scene) {
  const size_t n = scene->TriangleCount();
  int64_t copies = 0;
  for (size_t t = 0; t < n; ++t) {
    const uint32_t mat = scene->material[t];
    if (mat >= mirror.size() || !mirror[mat]) continue;
    for (int k : {0, 2, 1}) {
      scene->positions.push_back(scene->positions[3 * t + k]);
      scene->normals.push_back(-scene->normals[3 * t + k]);
      scene->uv0.push_back(scene->uv0[3 * t + k]);
      if (!scene->uv1.empty()) scene->uv1.push_back(scene->uv1[3 * t + k]);
    }
    scene->material.push_back(mat);
    if (!scene->lightmap_page.empty()) scene->lightmap_page.push_back(scene->lightmap_page[t]);
    ++copies;
  }
  if (copies > 0 && !scene->uv1.empty()) {
    scene->warnings.push_back(absl::StrCat(
        path,
        ": double-sided materials need lightmap texels on both sides; TEXCOORD_1 cannot "
        "hold them, so a new lightmap atlas is built"));
    scene->uv1.clear();
  }
  return copies;
}

}  // namespace rad::scene_internal
