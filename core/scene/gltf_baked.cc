#include "core/scene/gltf_baked.h"

#include <cmath>
#include <filesystem>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace rad::scene_internal {

namespace {

absl::Status ReadBakedEnvironment(const tinygltf::Model& model, const std::string& path,
                                  const SceneLimits& limits, Scene* scene) {
  if (!model.extras.IsObject() || !model.extras.Has("environment")) return absl::OkStatus();
  const tinygltf::Value& e = model.extras.Get("environment");
  auto bad = [&](const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": extras.environment: ", why));
  };
  if (!e.IsObject()) return bad("not an object");
  EnvironmentSettings s;
  if (e.Has("scale")) {
    if (!e.Get("scale").IsNumber()) return bad("scale is not a number");
    s.scale = e.Get("scale").GetNumberAsDouble();
    if (!(std::isfinite(s.scale) && s.scale >= 0)) return bad("scale must be finite and >= 0");
  }
  if (e.Has("radiance")) {
    const tinygltf::Value& r = e.Get("radiance");
    if (!r.IsArray() || r.ArrayLen() != 3) return bad("radiance is not 3 numbers");
    for (int k = 0; k < 3; ++k) {
      const tinygltf::Value& c = r.Get(k);
      if (!c.IsNumber() || !(c.GetNumberAsDouble() >= 0) || !std::isfinite(c.GetNumberAsDouble()))
        return bad("radiance is not 3 finite numbers >= 0");
      s.radiance[k] = static_cast<float>(c.GetNumberAsDouble());
    }
    s.kind = EnvironmentSettings::Kind::kUniform;
  } else if (e.Has("map")) {
    if (!e.Get("map").IsString()) return bad("map is not a string");
    s.map = e.Get("map").Get<std::string>();
    s.kind = EnvironmentSettings::Kind::kMap;
    // The map always lies next to the baked scene.
    SceneLimits confined = limits;
    confined.confine_to_directory = true;
    return LoadEnvironment(s, confined, scene);
  }
  return LoadEnvironment(s, limits, scene);
}

absl::Status ReadBakedLightmaps(const tinygltf::Model& model, const std::string& path,
                                Scene* scene) {
  namespace fs = std::filesystem;
  if (!model.extras.IsObject() || !model.extras.Has("lightmaps") ||
      !model.extras.Get("lightmaps").IsArray())
    return absl::OkStatus();
  const tinygltf::Value& files = model.extras.Get("lightmaps");
  for (size_t i = 0; i < files.ArrayLen(); ++i) {
    if (!files.Get(static_cast<int>(i)).IsString())
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": extras.lightmaps[", i, "] is not a string"));
    const std::string f = files.Get(static_cast<int>(i)).Get<std::string>();
    // Lightmap files are relative names inside the bake directory, never absolute paths.
    if (f.empty() || fs::path(f).is_absolute() || absl::StrContains(f, ".."))
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": extras.lightmaps[", i, "] = '", f, "' is not a relative name"));
    scene->lightmap_files.push_back((fs::path(path).parent_path() / f).string());
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status ReadBakedExtras(const tinygltf::Model& model, const std::string& path,
                             const SceneLimits& limits, Scene* scene) {
  if (auto st = ReadBakedEnvironment(model, path, limits, scene); !st.ok()) return st;
  return ReadBakedLightmaps(model, path, scene);
}

}  // namespace rad::scene_internal
