#include "core/bake/baked_scene.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>

#include <OpenImageIO/imageio.h>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/scene/image_io.h"

namespace rad {

absl::Status WriteBakedGltf(const Scene& scene, const Atlas& atlas,
                            const std::vector<std::string>& lightmap_files,
                            const std::string& dir) {
  using nlohmann::json;
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "textures", ec);
  if (ec) return absl::PermissionDeniedError(absl::StrCat(dir, ": ", ec.message()));
  json doc;
  doc["asset"] = {{"version", "2.0"}, {"generator", absl::StrCat("rad-baker ", RAD_VERSION)}};
  doc["extensionsUsed"] =
      json::array({"KHR_materials_emissive_strength", "KHR_materials_specular"});
  json images = json::array(), textures = json::array(), materials = json::array();
  for (size_t i = 0; i < scene.textures.size(); ++i) {
    const Texture& t = scene.textures[i];
    const std::string name = absl::StrCat("textures/texture_", i, ".png");
    // RGB, or RGBA where the texture has an alpha channel (masks: linear alpha, as PNG's).
    const int nc = t.alpha.empty() ? 3 : 4;
    std::vector<unsigned char> px(static_cast<size_t>(t.width) * t.height * nc);
    for (size_t k = 0; k < t.texels.size(); ++k) {
      for (int c = 0; c < 3; ++c) {
        const float v = std::clamp(t.texels[k][c], 0.0f, 1.0f);
        const float s = t.linear          ? v  // data (metallic-roughness): no transfer function
                        : v <= 0.0031308f ? 12.92f * v
                                          : 1.055f * std::pow(v, 1 / 2.4f) - 0.055f;
        px[nc * k + c] = static_cast<unsigned char>(std::lround(s * 255.0f));
      }
      if (nc == 4) px[4 * k + 3] = static_cast<unsigned char>(std::lround(t.alpha[k] * 255.0f));
    }
    const std::string path = (fs::path(dir) / name).string();
    auto out = OIIO::ImageOutput::create(path);
    if (!out || !out->open(path, OIIO::ImageSpec(t.width, t.height, nc, OIIO::TypeDesc::UINT8)) ||
        !out->write_image(OIIO::TypeDesc::UINT8, px.data()) || !out->close())
      return absl::InternalError(absl::StrCat(path, ": cannot write"));
    images.push_back({{"uri", name}});
    textures.push_back({{"source", i}});
  }
  for (const Material& m : scene.materials) {
    json jm = {{"name", m.name},
               {"pbrMetallicRoughness",
                {{"baseColorFactor", {m.kd.r, m.kd.g, m.kd.b, m.alpha_factor}},
                 {"metallicFactor", m.metallic},
                 {"roughnessFactor", m.roughness}}}};
    if (m.kd_texture >= 0)
      jm["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", m.kd_texture}};
    if (m.mr_texture >= 0)
      jm["pbrMetallicRoughness"]["metallicRoughnessTexture"] = {{"index", m.mr_texture}};
    // The dielectric F0 (Ks) as KHR_materials_specular over glTF's 0.04: factor 0 = none.
    const float ks_peak = std::max({m.ks.r, m.ks.g, m.ks.b});
    json ext = json::object();
    if (ks_peak <= 0) {
      ext["KHR_materials_specular"] = {{"specularFactor", 0.0}};
    } else if (m.ks != vec3(0.04f)) {
      ext["KHR_materials_specular"] = {
          {"specularFactor", ks_peak},
          {"specularColorFactor",
           {m.ks.r / ks_peak / 0.04f, m.ks.g / ks_peak / 0.04f, m.ks.b / ks_peak / 0.04f}}};
    }
    const float peak = std::max({m.ke.r, m.ke.g, m.ke.b});
    if (peak > 0) {
      const float s = std::max(peak, 1.0f);
      jm["emissiveFactor"] = {m.ke.r / s, m.ke.g / s, m.ke.b / s};
      if (s > 1) ext["KHR_materials_emissive_strength"] = {{"emissiveStrength", s}};
    }
    if (!ext.empty()) jm["extensions"] = ext;
    // Alpha masks; an MTL map_d (its own texture, not the base colour's) as an extra. Both
    // sides are already triangles of their own: said, so a load does not mirror them again.
    if (m.Masked()) {
      jm["alphaMode"] = "MASK";
      jm["alphaCutoff"] = m.alpha_cutoff;
      if (m.alpha_texture >= 0 && m.alpha_texture != m.kd_texture)
        jm["extras"]["rad_alpha_texture"] = m.alpha_texture;
    }
    if (m.double_sided) {
      jm["doubleSided"] = true;
      jm["extras"]["double_sided_copies"] = true;
    }
    materials.push_back(jm);
  }
  // Group triangles by (page, material).
  std::map<std::pair<uint32_t, uint32_t>, std::vector<uint32_t>> groups;
  for (size_t t = 0; t < scene.TriangleCount(); ++t)
    groups[{atlas.triangle_page[t], scene.material[t]}].push_back(static_cast<uint32_t>(t));
  std::string bin;
  json views = json::array(), accessors = json::array(), primitives = json::array();
  auto add_view = [&](const void* data, size_t bytes, int components, bool minmax, const float* mn,
                      const float* mx, size_t count) {
    while (bin.size() % 4) bin.push_back('\0');
    views.push_back({{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes}});
    bin.append(static_cast<const char*>(data), bytes);
    json acc = {{"bufferView", views.size() - 1},
                {"componentType", 5126},
                {"count", count},
                {"type", components == 3 ? "VEC3" : "VEC2"}};
    if (minmax) {
      acc["min"] = {mn[0], mn[1], mn[2]};
      acc["max"] = {mx[0], mx[1], mx[2]};
    }
    accessors.push_back(acc);
    return accessors.size() - 1;
  };
  for (const auto& [key, tris] : groups) {
    std::vector<vec3> pos, nrm;
    std::vector<vec2> uv0, uv1;
    Aabb box;
    for (uint32_t t : tris)
      for (int k = 0; k < 3; ++k) {
        pos.push_back(scene.positions[3 * t + k]);
        box.Extend(pos.back());
        nrm.push_back(scene.normals[3 * t + k]);
        uv0.push_back(scene.uv0[3 * t + k]);
        uv1.push_back(atlas.uv1[3 * t + k]);
      }
    const size_t np = pos.size();
    const size_t a_pos = add_view(pos.data(), np * 12, 3, true, &box.lo.x, &box.hi.x, np);
    const size_t a_nrm = add_view(nrm.data(), np * 12, 3, false, nullptr, nullptr, np);
    const size_t a_uv0 = add_view(uv0.data(), np * 8, 2, false, nullptr, nullptr, np);
    const size_t a_uv1 = add_view(uv1.data(), np * 8, 2, false, nullptr, nullptr, np);
    primitives.push_back(
        {{"attributes",
          {{"POSITION", a_pos}, {"NORMAL", a_nrm}, {"TEXCOORD_0", a_uv0}, {"TEXCOORD_1", a_uv1}}},
         {"material", key.second},
         {"mode", 4},
         {"extras",
          {{"lightmap", absl::StrCat("lightmaps/", lightmap_files.at(key.first))},
           {"lightmap_page", key.first}}}});
  }
  doc["buffers"] = json::array({{{"uri", "scene.bin"}, {"byteLength", bin.size()}}});
  doc["bufferViews"] = views;
  doc["accessors"] = accessors;
  doc["meshes"] = json::array({{{"name", "baked"}, {"primitives", primitives}}});
  // The scene's cameras, each a node whose matrix holds the camera's axes (glTF cameras look
  // along their -Z with +Y up) and position, so a job naming one can trace this bake.
  json nodes = json::array({{{"mesh", 0}}}), roots = json::array({0}), cameras = json::array();
  for (const SceneCamera& c : scene.cameras) {
    const glm::dvec3 right = glm::normalize(glm::cross(c.forward, c.up));
    const glm::dvec3 back = -c.forward;
    roots.push_back(nodes.size());
    nodes.push_back({{"camera", cameras.size()},
                     {"matrix",
                      {right.x, right.y, right.z, 0, c.up.x, c.up.y, c.up.z, 0, back.x, back.y,
                       back.z, 0, c.position.x, c.position.y, c.position.z, 1}}});
    cameras.push_back(
        {{"name", c.name},
         {"type", "perspective"},
         {"perspective", {{"yfov", c.vertical_fov_deg * kPi / 180.0}, {"znear", 1e-3}}}});
  }
  // The punctual lights, each a node whose -Z is the light's direction (KHR_lights_punctual),
  // so the tracer adds their highlights.
  json lights = json::array();
  for (const PunctualLight& l : scene.lights) {
    const glm::dvec3 back = -l.direction;
    const glm::dvec3 side = std::fabs(back.y) < 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(1, 0, 0);
    const glm::dvec3 right = glm::normalize(glm::cross(side, back));
    const glm::dvec3 up = glm::cross(back, right);
    roots.push_back(nodes.size());
    nodes.push_back({{"extensions", {{"KHR_lights_punctual", {{"light", lights.size()}}}}},
                     {"matrix",
                      {right.x, right.y, right.z, 0, up.x, up.y, up.z, 0, back.x, back.y, back.z, 0,
                       l.position.x, l.position.y, l.position.z, 1}}});
    json jl = {{"name", l.name},
               {"type", l.TypeName()},
               {"color", {l.color.r, l.color.g, l.color.b}},
               {"intensity", l.intensity}};
    if (l.range > 0) jl["range"] = l.range;
    if (l.type == PunctualLight::Type::kSpot)
      jl["spot"] = {{"innerConeAngle", l.inner_cone}, {"outerConeAngle", l.outer_cone}};
    lights.push_back(jl);
  }
  if (!lights.empty()) {
    doc["extensionsUsed"].push_back("KHR_lights_punctual");
    doc["extensions"] = {{"KHR_lights_punctual", {{"lights", lights}}}};
  }
  doc["nodes"] = nodes;
  doc["scenes"] = json::array({{{"nodes", roots}}});
  if (!cameras.empty()) doc["cameras"] = cameras;
  doc["scene"] = 0;
  doc["materials"] = materials;
  if (!images.empty()) {
    doc["images"] = images;
    doc["textures"] = textures;
  }
  doc["extras"] = {{"lightmap_quantity",
                    "H = irradiance / pi, linear float; outgoing diffuse radiance = Ke + Kd * H"},
                   {"lightmaps", json::array()}};
  for (const std::string& f : lightmap_files)
    doc["extras"]["lightmaps"].push_back(absl::StrCat("lightmaps/", f));
  // The sky the lightmaps were baked with (the map copied next to scene.gltf, float EXR).
  const Environment& env = scene.environment;
  if (env.kind == Environment::Kind::kUniform) {
    doc["extras"]["environment"] = {{"radiance", {env.radiance.r, env.radiance.g, env.radiance.b}},
                                    {"scale", env.scale}};
  } else if (env.kind == Environment::Kind::kMap && env.map) {
    const RgbImage img{env.map->width, env.map->height, env.map->texels};
    if (auto st = WriteExr((fs::path(dir) / "environment.exr").string(), img); !st.ok()) return st;
    doc["extras"]["environment"] = {{"map", "environment.exr"}, {"scale", env.scale}};
  }
  std::ofstream bf(fs::path(dir) / "scene.bin", std::ios::binary);
  bf.write(bin.data(), static_cast<std::streamsize>(bin.size()));
  std::ofstream gf(fs::path(dir) / "scene.gltf");
  gf << doc.dump(1) << "\n";
  if (!bf || !gf)
    return absl::InternalError(absl::StrCat(dir, ": cannot write scene.gltf/scene.bin"));
  return absl::OkStatus();
}

}  // namespace rad
