#include "core/scene/scene_loader.h"

#include <filesystem>
#include <memory>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "core/scene/loader_internal.h"
#include "core/util/check.h"

namespace rad {

namespace fs = std::filesystem;

namespace scene_internal {

absl::Status CheckFileSize(const std::string& path, const SceneLimits& limits) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    return absl::NotFoundError(absl::StrCat(path, ": no such file"));
  const uint64_t size = fs::file_size(path, ec);
  if (ec) return absl::NotFoundError(absl::StrCat(path, ": ", ec.message()));
  if (size > limits.max_file_bytes)
    return absl::ResourceExhaustedError(absl::StrCat(
        path, ": ", size, " bytes is over the limit of ", limits.max_file_bytes, " bytes"));
  return absl::OkStatus();
}

}  // namespace scene_internal

namespace {

// Drops degenerate triangles, checks the materials, computes the bounds.
absl::Status Finalize(const SceneLimits& limits, Scene* scene) {
  const size_t n = scene->TriangleCount();
  RAD_CHECK_EQ(scene->positions.size(), 3 * n);
  size_t out = 0;
  const bool has_uv1 = !scene->uv1.empty();
  for (size_t t = 0; t < n; ++t) {
    const dvec3 a(scene->positions[3 * t]), b(scene->positions[3 * t + 1]),
        c(scene->positions[3 * t + 2]);
    const double cross = glm::length(glm::cross(b - a, c - a));
    const double longest = std::max({glm::length(b - a), glm::length(c - b), glm::length(a - c)});
    // Zero area, or an area lost in float noise relative to its size: no usable normal.
    if (!(cross > 1e-12 * longest * longest)) {
      ++scene->degenerate_dropped;
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      scene->positions[3 * out + k] = scene->positions[3 * t + k];
      vec3 nrm = scene->normals[3 * t + k];
      if (!(glm::length(nrm) > 0.5f) || !IsFinite(nrm))
        nrm = vec3(glm::normalize(glm::cross(b - a, c - a)));
      scene->normals[3 * out + k] = nrm;
      scene->uv0[3 * out + k] = scene->uv0[3 * t + k];
      if (has_uv1) scene->uv1[3 * out + k] = scene->uv1[3 * t + k];
    }
    scene->material[out] = scene->material[t];
    if (!scene->lightmap_page.empty()) scene->lightmap_page[out] = scene->lightmap_page[t];
    ++out;
  }
  scene->positions.resize(3 * out);
  scene->normals.resize(3 * out);
  scene->uv0.resize(3 * out);
  if (has_uv1) scene->uv1.resize(3 * out);
  scene->material.resize(out);
  if (!scene->lightmap_page.empty()) scene->lightmap_page.resize(out);
  if (scene->degenerate_dropped > 0)
    scene->warnings.push_back(absl::StrCat(scene->source_path, ": dropped ",
                                           scene->degenerate_dropped, " degenerate triangle(s)"));
  if (out == 0)
    return absl::InvalidArgumentError(absl::StrCat(scene->source_path, ": no usable triangles (",
                                                   scene->degenerate_dropped,
                                                   " degenerate dropped)"));
  if (out > limits.max_triangles)
    return absl::ResourceExhaustedError(absl::StrCat(
        scene->source_path, ": ", out, " triangles is over the limit of ", limits.max_triangles));
  for (const Material& m : scene->materials) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(m.kd[k]) || m.kd[k] < 0 || m.kd[k] > 1)
        return absl::InvalidArgumentError(absl::StrCat(scene->source_path, ": material '", m.name,
                                                       "': diffuse albedo ", m.kd[k],
                                                       " is outside [0, 1]"));
      if (!std::isfinite(m.ke[k]) || m.ke[k] < 0)
        return absl::InvalidArgumentError(absl::StrCat(scene->source_path, ": material '", m.name,
                                                       "': emission ", m.ke[k],
                                                       " must be finite and >= 0"));
    }
  }
  for (const vec3& p : scene->positions) scene->bounds.Extend(p);
  return absl::OkStatus();
}

}  // namespace

absl::Status CheckConfined(const std::string& dir, const std::string& ref,
                           const std::string& what) {
  const fs::path r(ref);
  bool up = false;
  for (const fs::path& part : r.lexically_normal())
    if (part == "..") up = true;
  if (ref.empty() || r.is_absolute() || up)
    return absl::InvalidArgumentError(absl::StrCat(
        what, " '", ref, "' is outside the scene's directory (only relative names below it)"));
  std::error_code ec;
  const fs::path base = fs::weakly_canonical(dir.empty() ? fs::path(".") : fs::path(dir), ec);
  const fs::path full = fs::weakly_canonical(base / r, ec);
  const fs::path rel = full.lexically_relative(base);
  if (ec || rel.empty() || *rel.begin() == "..")
    return absl::InvalidArgumentError(
        absl::StrCat(what, " '", ref, "' leads outside the scene's directory (a link?)"));
  return absl::OkStatus();
}

absl::StatusOr<Scene> LoadScene(const std::string& path, const SceneLimits& limits) {
  if (auto st = scene_internal::CheckFileSize(path, limits); !st.ok()) return st;
  Scene scene;
  scene.source_path = path;
  const std::string ext = absl::AsciiStrToLower(fs::path(path).extension().string());
  absl::Status st;
  if (ext == ".obj") {
    st = scene_internal::LoadObj(path, limits, &scene);
  } else if (ext == ".gltf" || ext == ".glb") {
    st = scene_internal::LoadGltf(path, limits, &scene);
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": unknown scene format '", ext, "' (expected .obj, .gltf or .glb)"));
  }
  if (!st.ok()) return st;
  if (auto fs_st = Finalize(limits, &scene); !fs_st.ok()) return fs_st;
  return scene;
}

absl::Status LoadEnvironment(const EnvironmentSettings& settings, const SceneLimits& limits,
                             Scene* scene) {
  Environment& env = scene->environment;
  env = Environment();
  env.scale = settings.scale;
  switch (settings.kind) {
    case EnvironmentSettings::Kind::kNone:
      return absl::OkStatus();
    case EnvironmentSettings::Kind::kUniform:
      env.kind = Environment::Kind::kUniform;
      env.radiance = settings.radiance;
      return absl::OkStatus();
    case EnvironmentSettings::Kind::kMap:
      break;
  }
  const std::string dir = fs::path(scene->source_path).parent_path().string();
  const std::string what = absl::StrCat("environment.map '", settings.map, "'");
  if (limits.confine_to_directory)
    if (auto st = CheckConfined(dir, settings.map, "environment.map"); !st.ok()) return st;
  const std::string path = (fs::path(dir) / settings.map).string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    return absl::NotFoundError(absl::StrCat(what, ": no such file ", path));
  if (auto st = scene_internal::CheckFileSize(path, limits); !st.ok()) return st;
  uint64_t texels = 0;
  for (const Texture& t : scene->textures) texels += static_cast<uint64_t>(t.width) * t.height;
  auto tex = scene_internal::DecodeTexture(what, path, nullptr, limits, &texels);
  if (!tex.ok()) return tex.status();
  env.kind = Environment::Kind::kMap;
  env.map_name = settings.map;
  env.map = std::make_shared<const Texture>(*std::move(tex));
  return absl::OkStatus();
}

}  // namespace rad
