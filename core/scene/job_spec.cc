#include "core/scene/job_spec.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include <google/protobuf/util/json_util.h>

#include "absl/strings/str_cat.h"
#include "core/scene/default_view.h"
#include "core/scene/scene_files.h"

namespace rad {
namespace {

using radiosity::v1::JobSpec;

absl::Status FieldError(const std::string& field, double value, const std::string& rule) {
  return absl::InvalidArgumentError(absl::StrCat(field, "=", value, ": ", rule));
}

absl::StatusOr<dvec3> Vec3Field(const google::protobuf::RepeatedField<double>& f,
                                const std::string& name, const dvec3& fallback) {
  if (f.empty()) return fallback;
  if (f.size() != 3)
    return absl::InvalidArgumentError(
        absl::StrCat(name, ": needs exactly 3 numbers, got ", f.size()));
  dvec3 v(f[0], f[1], f[2]);
  for (int k = 0; k < 3; ++k)
    if (!std::isfinite(v[k]))
      return absl::InvalidArgumentError(absl::StrCat(name, "[", k, "] is not finite"));
  return v;
}

absl::Status IntRange(const std::string& field, int64_t v, int64_t lo, int64_t hi) {
  if (v < lo || v > hi)
    return absl::InvalidArgumentError(
        absl::StrCat(field, "=", v, ": must be in [", lo, ", ", hi, "]"));
  return absl::OkStatus();
}

}  // namespace

int DefaultBatchSize(int n) {
  // A shade-mode hemicube layer is 3N x 2N texels of RGBA32F (twice) + DEPTH32F = 216 N^2
  // bytes; capture mode has two sets of layers of 3N x N texels of R8UI + R32UI + RG32F +
  // DEPTH32F, and the emitters' R8UI (+ DEPTH32F with several emitting materials): at most
  // 66 N^2 bytes each with 8-bit codes, 84 N^2 with 32-bit ones (+ 48 N^2 textured: RGBA32F).
  return std::max(1, static_cast<int>((128ll << 20) / (216ll * n * n)));
}

absl::StatusOr<JobSpec> ParseJobSpecJson(const std::string& json, const std::string& source) {
  JobSpec spec;
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  options.case_insensitive_enum_parsing = false;
  const auto st = google::protobuf::util::JsonStringToMessage(json, &spec, options);
  if (!st.ok())
    return absl::InvalidArgumentError(absl::StrCat(source, ": ", std::string(st.message())));
  return spec;
}

absl::StatusOr<JobSpec> ReadJobSpecFile(const std::string& path) {
  std::ifstream f(path);
  if (!f) return absl::NotFoundError(absl::StrCat(path, ": cannot open spec file"));
  std::stringstream ss;
  ss << f.rdbuf();
  if (ss.str().size() > (16u << 20))
    return absl::ResourceExhaustedError(absl::StrCat(path, ": spec file over 16 MiB"));
  return ParseJobSpecJson(ss.str(), path);
}

absl::StatusOr<JobSettings> ResolveJobSpec(const JobSpec& spec, const Aabb& bounds,
                                           const std::vector<SceneCamera>& cameras,
                                           const Scene* scene) {
  JobSettings s;
  const double diag = bounds.Diagonal();
  // Bake.
  const auto& b = spec.bake();
  BakeSettings& bk = s.bake;
  bk.texel_size = b.has_texel_size() ? b.texel_size() : (diag > 0 ? diag / 128.0 : 1.0);
  if (!(bk.texel_size > 0) || !std::isfinite(bk.texel_size))
    return FieldError("bake.texel_size", bk.texel_size, "must be a finite number > 0");
  if (b.has_hemicube_resolution())
    bk.hemicube_resolution = static_cast<int>(b.hemicube_resolution());
  if (auto st = IntRange(
          "bake.hemicube_resolution",
          b.has_hemicube_resolution() ? b.hemicube_resolution() : bk.hemicube_resolution, 8, 1024);
      !st.ok())
    return st;
  if (bk.hemicube_resolution % 2 != 0)
    return FieldError("bake.hemicube_resolution", bk.hemicube_resolution,
                      "must be even (side faces are N x N/2)");
  if (b.has_max_passes()) {
    if (auto st = IntRange("bake.max_passes", b.max_passes(), 1, 10000); !st.ok()) return st;
    bk.max_passes = static_cast<int>(b.max_passes());
  }
  if (b.has_tolerance()) bk.tolerance = b.tolerance();
  if (!(bk.tolerance >= 0 && bk.tolerance <= 1))
    return FieldError("bake.tolerance", bk.tolerance, "must be in [0, 1]");
  if (b.has_interpolation_threshold()) bk.interpolation_threshold = b.interpolation_threshold();
  if (!(bk.interpolation_threshold >= 0 && bk.interpolation_threshold <= 10))
    return FieldError("bake.interpolation_threshold", bk.interpolation_threshold,
                      "must be in [0, 10]");
  if (b.has_adaptive_step()) {
    if (auto st = IntRange("bake.adaptive_step", b.adaptive_step(), 1, 64); !st.ok()) return st;
    bk.adaptive_step = static_cast<int>(b.adaptive_step());
    if ((bk.adaptive_step & (bk.adaptive_step - 1)) != 0)
      return FieldError("bake.adaptive_step", bk.adaptive_step, "must be a power of two");
  }
  if (bk.interpolation_threshold == 0) bk.adaptive_step = 1;
  if (b.has_max_page_size()) {
    if (auto st = IntRange("bake.max_page_size", b.max_page_size(), 64, 8192); !st.ok()) return st;
    bk.max_page_size = static_cast<int>(b.max_page_size());
  }
  if (b.has_batch_size()) {
    if (auto st = IntRange("bake.batch_size", b.batch_size(), 1, 65536); !st.ok()) return st;
    bk.batch_size = static_cast<int>(b.batch_size());
  }
  if (bk.batch_size == 0) bk.batch_size = DefaultBatchSize(bk.hemicube_resolution);
  if (b.has_transport_memory_mb()) {
    if (auto st = IntRange("bake.transport_memory_mb", b.transport_memory_mb(), 0, 1 << 20);
        !st.ok())
      return st;
    bk.transport_memory_mb = static_cast<int>(b.transport_memory_mb());
  }
  if (b.has_extrapolate()) bk.extrapolate = b.extrapolate();
  if (b.has_lod_pixels()) bk.lod_pixels = b.lod_pixels();
  if (!(bk.lod_pixels >= 0 && bk.lod_pixels <= 8))
    return FieldError("bake.lod_pixels", bk.lod_pixels, "must be in [0, 8]");

  // Camera: the scene's (named, else its first), else the default view (default_view.h) far
  // enough to see the whole box; the spec's fields override either field by field.
  const auto& c = spec.camera();
  CameraSettings& cam = s.camera;
  const dvec3 centre(bounds.Empty() ? vec3(0.0f) : bounds.Center());
  const SceneCamera* base = cameras.empty() ? nullptr : &cameras.front();
  if (!c.name().empty()) {
    base = nullptr;
    for (const SceneCamera& sc : cameras)
      if (sc.name == c.name()) base = &sc;
    if (base == nullptr) {
      std::string have;
      for (const SceneCamera& sc : cameras)
        absl::StrAppend(&have, have.empty() ? "" : ", ", "\"", sc.name, "\"");
      return absl::InvalidArgumentError(
          absl::StrCat("camera.name: the scene has no camera \"", c.name(), "\" (",
                       cameras.empty() ? "it has none" : absl::StrCat("it has ", have), ")"));
    }
  }
  if (base != nullptr) {
    cam.name = base->name;
    cam.vertical_fov_deg = base->vertical_fov_deg;
  }
  if (c.has_vertical_fov_deg()) cam.vertical_fov_deg = c.vertical_fov_deg();
  if (!(cam.vertical_fov_deg > 0 && cam.vertical_fov_deg < 180))
    return FieldError("camera.vertical_fov_deg", cam.vertical_fov_deg, "must be in (0, 180)");
  const double half_fov = 0.5 * cam.vertical_fov_deg * kPi / 180.0;
  const DefaultView view =
      base == nullptr && scene != nullptr ? ChooseDefaultView(*scene) : DefaultView();
  const double distance = (0.5 * diag) / std::tan(half_fov) + 0.5 * diag;
  dvec3 default_pos = view.inside ? centre : centre - view.direction * distance;
  dvec3 default_look = view.inside ? centre + view.direction * std::max(diag, 1e-6) : centre;
  dvec3 default_up = view.up;
  if (base != nullptr) {
    // Looked-at point: along the view, as far as the box centre is (only its direction counts).
    default_pos = base->position;
    const double along = glm::dot(centre - base->position, base->forward);
    default_look = base->position + base->forward * (along > 0 ? along : std::max(diag, 1.0));
    default_up = base->up;
  }
  auto pos = Vec3Field(c.position(), "camera.position", default_pos);
  if (!pos.ok()) return pos.status();
  auto look = Vec3Field(c.look_at(), "camera.look_at", default_look);
  if (!look.ok()) return look.status();
  auto up = Vec3Field(c.up(), "camera.up", default_up);
  if (!up.ok()) return up.status();
  cam.position = *pos;
  cam.look_at = *look;
  cam.up = *up;
  const dvec3 dir = cam.look_at - cam.position;
  if (!(glm::length(dir) > 0))
    return absl::InvalidArgumentError("camera.look_at: must differ from camera.position");
  if (!(glm::length(cam.up) > 0) ||
      glm::length(glm::cross(glm::normalize(dir), glm::normalize(cam.up))) < 1e-6)
    return absl::InvalidArgumentError(
        "camera.up: must be non-zero and not parallel to the view direction");

  const auto& im = spec.image();
  if (im.has_width()) s.image.width = static_cast<int>(im.width());
  if (im.has_height()) s.image.height = static_cast<int>(im.height());
  if (im.has_samples_per_pixel())
    s.image.samples_per_pixel = static_cast<int>(im.samples_per_pixel());
  if (auto st = IntRange("image.width", im.has_width() ? im.width() : s.image.width, 1, 16384);
      !st.ok())
    return st;
  if (auto st = IntRange("image.height", im.has_height() ? im.height() : s.image.height, 1, 16384);
      !st.ok())
    return st;
  if (static_cast<int64_t>(s.image.width) * s.image.height > (64ll << 20))
    return absl::ResourceExhaustedError(absl::StrCat("image.width x image.height = ", s.image.width,
                                                     " x ", s.image.height, ": over 64 Mpixel"));
  if (auto st =
          IntRange("image.samples_per_pixel",
                   im.has_samples_per_pixel() ? im.samples_per_pixel() : s.image.samples_per_pixel,
                   1, 65536);
      !st.ok())
    return st;

  const auto& tr = spec.trace();
  if (tr.has_max_depth()) s.trace.max_depth = static_cast<int>(tr.max_depth());
  if (tr.has_glossy_rays()) s.trace.glossy_rays = static_cast<int>(tr.glossy_rays());
  if (tr.has_tile_size()) s.trace.tile_size = static_cast<int>(tr.tile_size());
  if (tr.has_octree_max_depth()) s.trace.octree_max_depth = static_cast<int>(tr.octree_max_depth());
  if (tr.has_octree_leaf_size()) s.trace.octree_leaf_size = static_cast<int>(tr.octree_leaf_size());
  if (auto st = IntRange(
          "trace.octree_max_depth",
          tr.has_octree_max_depth() ? tr.octree_max_depth() : s.trace.octree_max_depth, 0, 24);
      !st.ok())
    return st;
  if (auto st = IntRange(
          "trace.octree_leaf_size",
          tr.has_octree_leaf_size() ? tr.octree_leaf_size() : s.trace.octree_leaf_size, 1, 1024);
      !st.ok())
    return st;
  if (auto st = IntRange("trace.max_depth", tr.has_max_depth() ? tr.max_depth() : s.trace.max_depth,
                         0, 64);
      !st.ok())
    return st;
  if (auto st = IntRange("trace.glossy_rays",
                         tr.has_glossy_rays() ? tr.glossy_rays() : s.trace.glossy_rays, 1, 1024);
      !st.ok())
    return st;
  // At most 1024: a tile's result (16 bytes a pixel) stays far below a message's 64 MiB.
  if (auto st = IntRange("trace.tile_size", tr.has_tile_size() ? tr.tile_size() : s.trace.tile_size,
                         1, 1024);
      !st.ok())
    return st;

  for (int i = 0; i < spec.probes_size(); ++i) {
    const std::string name = absl::StrCat("probes[", i, "]");
    auto p = Vec3Field(spec.probes(i).position(), name + ".position", dvec3(0.0));
    if (!p.ok()) return p.status();
    auto n = Vec3Field(spec.probes(i).normal(), name + ".normal", dvec3(0.0));
    if (!n.ok()) return n.status();
    if (spec.probes(i).position_size() != 3)
      return absl::InvalidArgumentError(name + ".position: required (3 numbers)");
    if (!(glm::length(*n) > 0))
      return absl::InvalidArgumentError(name + ".normal: must be 3 numbers, not all zero");
    s.probes.push_back({*p, glm::normalize(*n)});
  }
  if (spec.has_environment()) {
    const auto& e = spec.environment();
    EnvironmentSettings& env = s.environment;
    env.scale = e.has_scale() ? e.scale() : 1.0;
    if (!(std::isfinite(env.scale) && env.scale >= 0))
      return FieldError("environment.scale", env.scale, "must be a finite number >= 0");
    if (e.radiance_size() > 0 && !e.map().empty())
      return absl::InvalidArgumentError(
          "environment: radiance and map are exclusive (a uniform sky or a map)");
    if (e.radiance_size() > 0) {
      auto r = Vec3Field(e.radiance(), "environment.radiance", dvec3(0.0));
      if (!r.ok()) return r.status();
      for (int k = 0; k < 3; ++k)
        if ((*r)[k] < 0)
          return FieldError(absl::StrCat("environment.radiance[", k, "]"), (*r)[k],
                            "must be >= 0 (cd/m²)");
      env.kind = EnvironmentSettings::Kind::kUniform;
      env.radiance = vec3(*r);
    } else if (!e.map().empty()) {
      if (auto st = ValidateSceneFileName(e.map(), "environment.map"); !st.ok()) return st;
      env.kind = EnvironmentSettings::Kind::kMap;
      env.map = e.map();
    }
  }
  s.seed = spec.seed();
  s.bake_only = spec.bake_only();
  return s;
}

absl::StatusOr<JobSpec> TraceSpecFromBake(const nlohmann::json& baked, const JobSpec* user,
                                          const std::string& source) {
  using nlohmann::json;
  if (!baked.is_object())
    return absl::InvalidArgumentError(absl::StrCat(source, ": bake settings are not an object"));
  json merged = json::object();
  for (const char* key : {"camera", "image", "trace", "seed"})
    if (baked.contains(key)) merged[key] = baked[key];
  // The bake's camera as resolved (its position etc.), not by name.
  std::string baked_camera;
  if (merged.contains("camera") && merged["camera"].is_object()) {
    baked_camera = merged["camera"].value("name", "");
    merged["camera"].erase("name");
  }
  if (user != nullptr) {
    std::string text;
    google::protobuf::util::JsonPrintOptions opt;
    opt.preserve_proto_field_names = true;
    if (!google::protobuf::util::MessageToJsonString(*user, &text, opt).ok())
      return absl::InternalError("cannot print the spec");
    const json u = json::parse(text);
    if (u.contains("probes"))
      return absl::InvalidArgumentError(
          "probes: belong to the bake (rad-baker bake --spec), not to the image stage");
    // The bake's settings and its sky may be repeated (a service job's spec has them), not
    // changed: a field that differs from the bake's is an error.
    // Equal to float precision: float fields (environment.radiance) come back from the
    // bake's report as the float's exact double (0.12 -> 0.11999999731779099).
    auto same_number = [](const json& a, const json& b) {
      return a.is_number() && b.is_number()
                 ? std::fabs(a.get<double>() - b.get<double>()) <=
                       1e-6 * std::max(std::fabs(a.get<double>()), std::fabs(b.get<double>()))
                 : a == b;
    };
    auto same_value = [&](const json& a, const json& b) {
      if (!a.is_array() || !b.is_array()) return same_number(a, b);
      if (a.size() != b.size()) return false;
      for (size_t k = 0; k < a.size(); ++k)
        if (!same_number(a[k], b[k])) return false;
      return true;
    };
    for (const char* part : {"bake", "environment"}) {
      if (!u.contains(part)) continue;
      const json& have = baked.contains(part) ? baked[part] : json::object();
      for (const auto& [field, value] : u[part].items()) {
        if (!have.contains(field) || !same_value(value, have[field]))
          return absl::InvalidArgumentError(
              absl::StrCat(part, ".", field, "=", value.dump(), ": the bake in ", source, " used ",
                           have.contains(field) ? have[field].dump() : "its default",
                           "; a finished bake cannot change (bake again with rad-baker)"));
      }
    }
    // Another camera the user names replaces the bake's: its fields come from the baked
    // scene's cameras (rad-baker writes them into scene.gltf), then the user's own fields. The
    // bake's own camera named again keeps the bake's resolved values.
    json user_camera = u.value("camera", json::object());
    const std::string named = user_camera.value("name", "");
    if (named == baked_camera) user_camera.erase("name");
    if (!named.empty() && named != baked_camera) merged.erase("camera");
    if (!user_camera.empty()) {
      if (!merged.contains("camera")) merged["camera"] = json::object();
      for (const auto& [field, value] : user_camera.items()) merged["camera"][field] = value;
    }
    for (const char* key : {"image", "trace"}) {
      if (!u.contains(key)) continue;
      if (!merged.contains(key)) merged[key] = json::object();
      for (const auto& [field, value] : u[key].items()) merged[key][field] = value;
    }
    if (u.contains("seed")) merged["seed"] = u["seed"];
  }
  return ParseJobSpecJson(merged.dump(), source);
}

namespace {

// As the spec writes it: {} (none), {radiance, scale} or {map, scale}.
nlohmann::json EnvironmentJson(const EnvironmentSettings& e) {
  using nlohmann::json;
  switch (e.kind) {
    case EnvironmentSettings::Kind::kNone:
      return json::object();
    case EnvironmentSettings::Kind::kUniform:
      return {{"radiance", {e.radiance.r, e.radiance.g, e.radiance.b}}, {"scale", e.scale}};
    case EnvironmentSettings::Kind::kMap:
      return {{"map", e.map}, {"scale", e.scale}};
  }
  return json::object();
}

}  // namespace

nlohmann::json SettingsToJson(const JobSettings& s) {
  using nlohmann::json;
  auto v3 = [](const dvec3& v) { return json::array({v.x, v.y, v.z}); };
  json probes = json::array();
  for (const ProbeSpec& p : s.probes)
    probes.push_back({{"position", v3(p.position)}, {"normal", v3(p.normal)}});
  return {
      {"camera",
       {{"name", s.camera.name},
        {"position", v3(s.camera.position)},
        {"look_at", v3(s.camera.look_at)},
        {"up", v3(s.camera.up)},
        {"vertical_fov_deg", s.camera.vertical_fov_deg}}},
      {"image",
       {{"width", s.image.width},
        {"height", s.image.height},
        {"samples_per_pixel", s.image.samples_per_pixel}}},
      {"bake",
       {{"texel_size", s.bake.texel_size},
        {"hemicube_resolution", s.bake.hemicube_resolution},
        {"max_passes", s.bake.max_passes},
        {"tolerance", s.bake.tolerance},
        {"interpolation_threshold", s.bake.interpolation_threshold},
        {"adaptive_step", s.bake.adaptive_step},
        {"max_page_size", s.bake.max_page_size},
        {"batch_size", s.bake.batch_size},
        {"extrapolate", s.bake.extrapolate},
        {"transport_memory_mb", s.bake.transport_memory_mb},
        {"lod_pixels", s.bake.lod_pixels}}},
      {"trace",
       {{"max_depth", s.trace.max_depth},
        {"glossy_rays", s.trace.glossy_rays},
        {"tile_size", s.trace.tile_size},
        {"octree_max_depth", s.trace.octree_max_depth},
        {"octree_leaf_size", s.trace.octree_leaf_size}}},
      {"probes", probes},
      {"environment", EnvironmentJson(s.environment)},
      {"seed", s.seed},
      {"bake_only", s.bake_only},
  };
}

}  // namespace rad
