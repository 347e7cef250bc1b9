#include "core/scene/job_spec.h"

#include <gtest/gtest.h>

namespace rad {
namespace {

Aabb UnitBox(float size) {
  Aabb b;
  b.Extend(vec3(0.0f));
  b.Extend(vec3(size));
  return b;
}

radiosity::v1::JobSpec JobSpecOf(const std::string& json) {
  return *ParseJobSpecJson(json, "spec");
}

absl::StatusOr<JobSettings> Resolve(const std::string& json, float size = 1) {
  auto spec = ParseJobSpecJson(json, "spec.json");
  if (!spec.ok()) return spec.status();
  return ResolveJobSpec(*spec, UnitBox(size));
}

TEST(JobSpec, DefaultsAreRelativeToTheScene) {
  auto s = Resolve("{}", 1000);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_NEAR(s->bake.texel_size, std::sqrt(3.0) * 1000 / 128, 1e-3);
  EXPECT_EQ(s->bake.hemicube_resolution, 64);
  EXPECT_EQ(s->trace.glossy_rays, 16);
  EXPECT_EQ(s->bake.batch_size, DefaultBatchSize(64));
  auto small = Resolve("{}", 1e-3f);
  ASSERT_TRUE(small.ok());
  EXPECT_NEAR(small->bake.texel_size / s->bake.texel_size, 1e-6, 1e-9);
}

TEST(JobSpec, SnakeAndCamelCaseNames) {
  auto a = Resolve(R"({"bake": {"texel_size": 2.5, "max_passes": 3}, "bake_only": true})");
  auto b = Resolve(R"({"bake": {"texelSize": 2.5, "maxPasses": 3}, "bakeOnly": true})");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->bake.texel_size, 2.5);
  EXPECT_EQ(b->bake.texel_size, 2.5);
  EXPECT_EQ(a->bake.max_passes, 3);
  EXPECT_TRUE(a->bake_only && b->bake_only);
}

TEST(JobSpec, UnknownFieldsAreErrorsNamingTheField) {
  auto s = Resolve(R"({"bake": {"texel_sise": 1}})");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.status().message().find("texel_sise"), std::string::npos) << s.status();
  EXPECT_NE(s.status().message().find("spec.json"), std::string::npos) << s.status();
  EXPECT_FALSE(Resolve(R"({"colour": 1})").ok());
  EXPECT_FALSE(Resolve(R"({"bake": )").ok());  // malformed JSON
}

TEST(JobSpec, ExplicitZeroIsHonouredAndRangesNameTheField) {
  struct Case {
    const char* json;
    const char* field;
  };
  const Case cases[] = {
      {R"({"bake": {"texel_size": -1}})", "bake.texel_size=-1"},
      {R"({"bake": {"texel_size": 0}})", "bake.texel_size=0"},
      {R"({"bake": {"max_passes": 0}})", "bake.max_passes=0"},
      {R"({"bake": {"hemicube_resolution": 63}})", "bake.hemicube_resolution=63"},
      {R"({"bake": {"hemicube_resolution": 4}})", "bake.hemicube_resolution=4"},
      {R"({"bake": {"tolerance": 2}})", "bake.tolerance=2"},
      {R"({"bake": {"adaptive_step": 3}})", "bake.adaptive_step=3"},
      {R"({"bake": {"transport_memory_mb": 1048577}})", "bake.transport_memory_mb=1048577"},
      {R"({"bake": {"transport_memory_mb": -1}})", "transport_memory_mb"},
      {R"({"bake": {"lod_pixels": -0.5}})", "bake.lod_pixels=-0.5"},
      {R"({"bake": {"lod_pixels": 9}})", "bake.lod_pixels=9"},
      {R"({"bake": {"lod_pixels": "far"}})", "lod_pixels"},
      {R"({"image": {"width": 0}})", "image.width=0"},
      {R"({"trace": {"glossy_rays": 0}})", "trace.glossy_rays=0"},
      {R"({"trace": {"tile_size": 1025}})", "trace.tile_size=1025"},
      {R"({"camera": {"vertical_fov_deg": 0}})", "camera.vertical_fov_deg=0"},
      {R"({"camera": {"position": [1, 2]}})", "camera.position"},
      {R"({"camera": {"position": [0, 0, 0], "look_at": [0, 0, 0]}})", "camera.look_at"},
      {R"({"probes": [{"position": [0, 0, 0], "normal": [0, 0, 0]}]})", "probes[0].normal"},
      {R"({"probes": [{"normal": [0, 1, 0]}]})", "probes[0].position"},
  };
  for (const Case& c : cases) {
    auto s = Resolve(c.json);
    ASSERT_FALSE(s.ok()) << c.json;
    EXPECT_NE(s.status().message().find(c.field), std::string::npos)
        << c.json << " -> " << s.status();
  }
  // 0 where 0 is allowed is kept, not replaced by the default.
  auto zero = Resolve(R"({"bake": {"interpolation_threshold": 0, "tolerance": 0}})");
  ASSERT_TRUE(zero.ok());
  EXPECT_EQ(zero->bake.interpolation_threshold, 0.0);
  EXPECT_EQ(zero->bake.tolerance, 0.0);
  EXPECT_EQ(zero->bake.adaptive_step, 1);
  auto off = Resolve(R"({"bake": {"transport_memory_mb": 0}})");
  ASSERT_TRUE(off.ok());
  EXPECT_EQ(off->bake.transport_memory_mb, 0);
  EXPECT_EQ(Resolve("{}")->bake.transport_memory_mb, 4096);
  EXPECT_EQ(Resolve("{}")->bake.lod_pixels, 0.5);
  EXPECT_EQ(Resolve(R"({"bake": {"lod_pixels": 0}})")->bake.lod_pixels, 0.0);
}

// The sky: a uniform radiance or a map, exclusive; bad values name the field; the image
// stage of a finished bake cannot bring another.
TEST(JobSpec, EnvironmentIsARadianceOrAMap) {
  auto none = Resolve("{}");
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->environment.kind, EnvironmentSettings::Kind::kNone);
  auto uniform = Resolve(R"({"environment": {"radiance": [1, 2, 3], "scale": 0.5}})");
  ASSERT_TRUE(uniform.ok()) << uniform.status();
  EXPECT_EQ(uniform->environment.kind, EnvironmentSettings::Kind::kUniform);
  EXPECT_EQ(uniform->environment.radiance, vec3(1, 2, 3));
  EXPECT_EQ(uniform->environment.scale, 0.5);
  auto map = Resolve(R"({"environment": {"map": "sky/studio.exr"}})");
  ASSERT_TRUE(map.ok()) << map.status();
  EXPECT_EQ(map->environment.kind, EnvironmentSettings::Kind::kMap);
  EXPECT_EQ(map->environment.map, "sky/studio.exr");
  EXPECT_EQ(map->environment.scale, 1);
  EXPECT_EQ(SettingsToJson(*map)["environment"]["map"], "sky/studio.exr");
  const std::pair<const char*, const char*> bad[] = {
      {R"({"environment": {"radiance": [1, -2, 3]}})", "environment.radiance[1]=-2: must be >= 0"},
      {R"({"environment": {"radiance": [1, 2]}})", "environment.radiance: needs exactly 3 numbers"},
      {R"({"environment": {"radiance": [1, 1, 1], "map": "a.exr"}})",
       "environment: radiance and map are exclusive"},
      {R"({"environment": {"map": "../outside.exr"}})", "environment.map"},
      {R"({"environment": {"map": "/abs.exr"}})", "environment.map"},
      {R"({"environment": {"radiance": [1, 1, 1], "scale": -1}})",
       "environment.scale=-1: must be a finite number >= 0"},
      {R"({"environment": {"radiance": [1, 1, 1], "colour": 2}})", "colour"},
  };
  for (const auto& [json, message] : bad) {
    auto r = Resolve(json);
    ASSERT_FALSE(r.ok()) << json;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << r.status();
    EXPECT_NE(r.status().message().find(message), std::string::npos) << r.status();
  }
  // The image stage of a bake may repeat its sky (a service job's spec does), not change it.
  const radiosity::v1::JobSpec same =
      JobSpecOf(R"({"environment": {"radiance": [1, 2, 3], "scale": 0.5}})");
  EXPECT_TRUE(TraceSpecFromBake(SettingsToJson(*uniform), &same, "bake/report.json").ok());
  // Radiance is a float: the bake's report holds 0.12f as 0.11999999731779099, the same value.
  const char* tenths = R"({"environment": {"radiance": [0.12, 0.16, 0.25]}})";
  const radiosity::v1::JobSpec repeated = JobSpecOf(tenths);
  auto tenths_trace = TraceSpecFromBake(SettingsToJson(*Resolve(tenths)), &repeated, "r.json");
  EXPECT_TRUE(tenths_trace.ok()) << tenths_trace.status();
  const radiosity::v1::JobSpec other = JobSpecOf(R"({"environment": {"radiance": [1, 1, 1]}})");
  auto trace = TraceSpecFromBake(SettingsToJson(*uniform), &other, "bake/report.json");
  ASSERT_FALSE(trace.ok());
  EXPECT_NE(trace.status().message().find("environment.radiance=[1,1,1]: the bake in "
                                          "bake/report.json used [1.0,2.0,3.0]"),
            std::string::npos)
      << trace.status();
}

TEST(JobSpec, SettingsRoundTripThroughTheReport) {
  auto s = Resolve(
      R"({"bake": {"texel_size": 4}, "seed": 7, "probes": [{"position": [1,2,3], "normal": [0,2,0]}]})");
  ASSERT_TRUE(s.ok());
  const nlohmann::json j = SettingsToJson(*s);
  EXPECT_EQ(j["bake"]["texel_size"], 4.0);
  EXPECT_EQ(j["seed"], 7);
  EXPECT_EQ(j["probes"][0]["normal"][1], 1.0);  // normalised
  // The report's settings are themselves a valid spec.
  auto again = ParseJobSpecJson(j.dump(), "report");
  ASSERT_TRUE(again.ok()) << again.status();
}

// The scene's cameras: the first by default, another by camera.name; the spec's own fields
// override the chosen camera's field by field; a name the scene lacks lists those it has.
TEST(JobSpec, CameraComesFromTheSceneByNameAndTheSpecOverridesIt) {
  std::vector<SceneCamera> cams(2);
  cams[0].name = "front";
  cams[0].position = dvec3(0.5, 0.5, -3);
  cams[0].forward = dvec3(0, 0, 1);
  cams[0].vertical_fov_deg = 30;
  cams[1].name = "top";
  cams[1].position = dvec3(0.5, 4, 0.5);
  cams[1].forward = dvec3(0, -1, 0);
  cams[1].up = dvec3(0, 0, 1);
  cams[1].vertical_fov_deg = 60;
  auto resolve = [&](const std::string& json) {
    auto spec = ParseJobSpecJson(json, "spec.json");
    EXPECT_TRUE(spec.ok()) << spec.status();
    return ResolveJobSpec(*spec, UnitBox(1), cams);
  };
  auto first = resolve("{}");
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_EQ(first->camera.name, "front");
  EXPECT_EQ(first->camera.position, dvec3(0.5, 0.5, -3));
  EXPECT_EQ(first->camera.look_at, dvec3(0.5, 0.5, 0.5));  // along the view, as far as the centre
  EXPECT_EQ(first->camera.vertical_fov_deg, 30);
  auto top = resolve(R"({"camera": {"name": "top", "vertical_fov_deg": 45}})");
  ASSERT_TRUE(top.ok()) << top.status();
  EXPECT_EQ(top->camera.position, dvec3(0.5, 4, 0.5));
  EXPECT_EQ(top->camera.up, dvec3(0, 0, 1));
  EXPECT_EQ(top->camera.vertical_fov_deg, 45);
  auto moved = resolve(R"({"camera": {"position": [0.5, 0.5, -9]}})");
  ASSERT_TRUE(moved.ok());
  EXPECT_EQ(moved->camera.position, dvec3(0.5, 0.5, -9));
  EXPECT_EQ(moved->camera.vertical_fov_deg, 30);  // the rest still the file's camera
  auto unknown = resolve(R"({"camera": {"name": "side"}})");
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(unknown.status().message().find(
                R"(camera.name: the scene has no camera "side" (it has "front", "top"))"),
            std::string::npos)
      << unknown.status();
  // Without scene cameras: the default view, and a name is an error.
  auto spec = ParseJobSpecJson(R"({"camera": {"name": "front"}})", "spec.json");
  EXPECT_NE(ResolveJobSpec(*spec, UnitBox(1)).status().message().find("(it has none)"),
            std::string::npos);
  EXPECT_EQ(ResolveJobSpec(JobSpecOf("{}"), UnitBox(1))->camera.name, "");
  // The image stage of a bake keeps the bake's resolved camera, also when it is named again;
  // another name drops it (resolved from the baked scene's cameras).
  const nlohmann::json baked = SettingsToJson(*top);
  const radiosity::v1::JobSpec name_top = JobSpecOf(R"({"camera": {"name": "top"}})"),
                               name_front = JobSpecOf(R"({"camera": {"name": "front"}})");
  auto same = TraceSpecFromBake(baked, &name_top, "b");
  ASSERT_TRUE(same.ok()) << same.status();
  EXPECT_EQ(same->camera().name(), "");
  EXPECT_EQ(same->camera().position_size(), 3);
  auto other = TraceSpecFromBake(baked, &name_front, "b");
  ASSERT_TRUE(other.ok()) << other.status();
  EXPECT_EQ(other->camera().name(), "front");
  EXPECT_EQ(other->camera().position_size(), 0);
  auto plain = TraceSpecFromBake(baked, nullptr, "b");
  ASSERT_TRUE(plain.ok());
  EXPECT_EQ(plain->camera().name(), "");
  EXPECT_EQ(plain->camera().vertical_fov_deg(), 45);
}

}  // namespace
}  // namespace rad
