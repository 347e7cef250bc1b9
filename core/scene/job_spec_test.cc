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

}  // namespace
}  // namespace rad
