// Punctual lights against closed forms, baked (every lightmap texel and the report's probes)
// and traced (pixels), at scene scales 1e-3, 1 and 1e4 (docs/materials.md, "Units"):
// - a point light of I cd at distance d over a floor: E = I cos(theta) / d², H = E / pi;
// - a spot light: the same times the KHR_lights_punctual cone falloff
//   t = clamp((cos(angle) - cos outer) / (cos inner - cos outer), 0, 1), t²; 0 outside;
// - a directional light of E_n lux with a black occluder: lit texels H = E_n cos(theta) / pi,
//   shadowed ones 0 (the occluder's underside is black, the floor cannot see itself, so
//   nothing else arrives);
// - the highlight of a point light on a metal floor seen and lit from straight above:
//   GGX at its peak, f = F0 / (4 pi alpha²), so the pixel reads F0 I / (4 pi alpha² d²).
// Scenes: testing/light_scenes.h (a glTF file written by the test, baked with rad-baker's
// pipeline, traced from the bake's scene.gltf).
#include <cmath>

#include <gtest/gtest.h>

#include "testing/gl_fixture.h"
#include "testing/light_scenes.h"

namespace rad::testing {
namespace {

using json = nlohmann::json;

TEST(PunctualLights, PointLightOverAFloorGivesICosThetaOverDSquared) {
  RAD_REQUIRE_GL();
  // Three scales, and a light 1e8 times brighter.
  const std::pair<double, double> cases[] = {{1e-3, 1}, {1, 1}, {1e4, 1}, {1, 1e8}};
  for (const auto& [scale, brightness] : cases) {
    SCOPED_TRACE(scale);
    SCOPED_TRACE(brightness);
    LightScene s;
    s.scale = scale;
    // 10 cd at scale 1; x scale² keeps E (lux) the same at every scale.
    const double intensity = 10 * scale * scale * brightness;
    s.light = {{"type", "point"}, {"intensity", intensity}, {"color", {1, 1, 1}}};
    s.light_position = {0.2, 0.5, -0.1};
    const auto h = PointLightOnFloor(s.light_position * scale, intensity);
    Result r = BakeAndTrace(s, "point", {{0.2, 0, -0.1}, {-0.5, 0, 0.5}});
    const double peak = intensity / (0.25 * scale * scale) / kPi;
    EXPECT_GT(ExpectTexels(r, h, peak), 1500);
    EXPECT_EQ(r.bake.report["scene"]["lights"]["point"], 1);
    EXPECT_EQ(r.bake.report["scene"]["emissive_triangles"], 0);
    ASSERT_EQ(r.bake.probes.size(), 2u);
    for (const ProbeResult& p : r.bake.probes) {
      const double want = kPi * h(dvec3(p.surface_point));
      EXPECT_NEAR(p.irradiance.g, want, 0.01 * want) << p.spec.position.x;
    }
    ExpectPixels(r, scale, h, 0.5, peak, 0.002);
  }
}

TEST(PunctualLights, SpotLightFollowsTheConeFalloff) {
  RAD_REQUIRE_GL();
  const double inner = 0.3, outer = 0.6;
  for (double scale : kScales) {
    SCOPED_TRACE(scale);
    LightScene s;
    s.scale = scale;
    const double intensity = 4 * scale * scale;
    s.light = {{"type", "spot"},
               {"intensity", intensity},
               {"spot", {{"innerConeAngle", inner}, {"outerConeAngle", outer}}}};
    s.light_position = {0, 0.6, 0};
    s.light_direction = {0, -1, 0};
    const dvec3 l = s.light_position * scale;
    int inside = 0, ramp = 0, outside = 0;
    auto h = [&](const dvec3& p) {
      const dvec3 d = l - p;
      const double d2 = glm::dot(d, d), cos_axis = d.y / std::sqrt(d2);
      double t = (cos_axis - std::cos(outer)) / (std::cos(inner) - std::cos(outer));
      t = std::clamp(t, 0.0, 1.0);
      return intensity * t * t * cos_axis / d2 / kPi;
    };
    auto classify = [&](const dvec3& p) {
      const double a = std::acos(glm::normalize(l - p).y);
      (a < inner ? inside : a < outer ? ramp : outside)++;
      return false;
    };
    Result r = BakeAndTrace(s, "spot", {});
    const double peak = intensity / (0.36 * scale * scale) / kPi;
    ExpectTexels(r, h, peak, classify);
    // The bilinear lookup of the cone's t² ramp (0.22 wide here, 4.5 texels) is off by up to
    // texel² / 8 x its curvature 2 (dt/dr)² = 0.0125 of the peak; within 1.5 texels of the
    // cone's edges (where the slope jumps) by more: those pixels are left out.
    auto near_cone_edge = [&](const dvec3& p) {
      const double radius = glm::length(glm::dvec2(p.x, p.z)) / scale;
      for (double cone : {inner, outer})
        if (std::fabs(radius - 0.6 * std::tan(cone)) < 1.5 * 0.05) return true;
      return false;
    };
    ExpectPixels(r, scale, h, 0.5, peak, 0.015, near_cone_edge);
    EXPECT_GT(inside, 30);
    EXPECT_GT(ramp, 100);
    EXPECT_GT(outside, 500);
  }
}

// A shadow smaller than the adaptive grid (bake.adaptive_step 8 texels, the default): the sun
// straight down through a 4-texel occluder over the floor's texel 20 of 40, between the coarse
// grid's texels 16 and 24, both lit. Interpolated texels must still get their own shadow (the
// solver interpolates H minus the lights' shadowed term; with the unshadowed term subtracted
// instead, the lit grid texels agreed and the shadow was interpolated away).
TEST(PunctualLights, AShadowSmallerThanTheAdaptiveGridIsKept) {
  RAD_REQUIRE_GL();
  const double lux = 5, occ_half = 0.1;  // 0.2 wide: 4 texels of 0.05
  for (double scale : {1.0, 1e4}) {
    SCOPED_TRACE(scale);
    LightScene s;
    s.scale = scale;
    s.quads.push_back(Horizontal(occ_half, 0.3, false, 1));
    s.light = {{"type", "directional"}, {"intensity", lux}};
    s.light_position = {0, 1, 0};
    s.light_direction = {0, -1, 0};
    const double lit = lux / kPi;
    auto extent = [&](const dvec3& p) {
      return std::max(std::fabs(p.x), std::fabs(p.z)) / (scale * occ_half);
    };
    auto h = [&](const dvec3& p) { return extent(p) < 1 ? 0.0 : lit; };
    int shadowed = 0;
    auto skip = [&](const dvec3& p) {  // texel centres lie off the edge; leave 1 texel out
      if (std::fabs(extent(p) - 1) < 0.05 / occ_half) return true;
      shadowed += extent(p) < 1;
      return false;
    };
    Result r = BakeAndTrace(s, "small_shadow", {});
    ExpectTexels(r, h, lit, skip);
    EXPECT_GE(shadowed, 4);
    EXPECT_GT(r.bake.solve.total_interpolated, 0) << "adaptive sampling must be on for this test";
  }
}

TEST(PunctualLights, DirectionalLightIsShadowedByAnOccluder) {
  RAD_REQUIRE_GL();
  const dvec3 dir = glm::normalize(dvec3(0.5, -1, 0.2));  // the way the light travels
  const double lux = 5, occ_y = 0.3, occ_half = 0.2;
  for (double scale : kScales) {
    SCOPED_TRACE(scale);
    LightScene s;
    s.scale = scale;
    s.quads.push_back(Horizontal(occ_half, occ_y, false, 1));
    s.light = {{"type", "directional"}, {"intensity", lux}};
    s.light_position = {0, 1, 0};
    s.light_direction = dir;
    const double lit = lux * -dir.y / kPi;
    // Where the ray towards the sun from p crosses the occluder's plane, in occluder units
    // (|x|, |z| < 1 inside).
    auto shadow_coord = [&](const dvec3& p) {
      const dvec3 q = p / scale + (-dir) * (occ_y / -dir.y);
      return glm::dvec2(q.x, q.z) / occ_half;
    };
    // The larger of |x|, |z| there: under 1 in the shadow.
    auto shadow_extent = [&](const dvec3& p) {
      const glm::dvec2 c = shadow_coord(p);
      return std::max(std::fabs(c.x), std::fabs(c.y));
    };
    auto h = [&](const dvec3& p) { return shadow_extent(p) < 1 ? 0.0 : lit; };
    // Texels within 1.5 texels (0.075 / 0.2 occluder units) of the shadow's edge are left out
    // (and pixels within 3 texels: the lightmap's bilinear lookup blurs the edge).
    auto near_edge = [&](double texels) {
      return [&, texels](const dvec3& p) {
        return std::fabs(shadow_extent(p) - 1) < texels * 0.05 / occ_half;
      };
    };
    int shadowed = 0, lit_count = 0;
    auto count = [&](const dvec3& p) {
      if (near_edge(1.5)(p)) return true;
      (shadow_extent(p) < 1 ? shadowed : lit_count)++;
      return false;
    };
    Result r = BakeAndTrace(s, "sun", {});
    ExpectTexels(r, h, lit, count);
    EXPECT_GE(shadowed, 16);  // about (0.4 - 2 x 0.075)² / 0.05² = 25, by the texel grid
    EXPECT_GT(lit_count, 1000);
    // Pixels that see the occluder (from above: its back) or come within a texel of it are
    // left out too: the camera is at (0, 2, 0) x scale.
    auto hidden = [&](const dvec3& p) {
      const dvec3 cam(0, 2 * scale, 0);
      const dvec3 q = cam + (p - cam) * ((2 - occ_y) / 2);
      const double m = std::max(std::fabs(q.x), std::fabs(q.z)) / scale;
      return m < occ_half + 0.05 || near_edge(3)(p);
    };
    ExpectPixels(r, scale, h, 0.5, lit, 0.002, hidden);
    ASSERT_TRUE(r.tracer);
  }
}

TEST(PunctualLights, PointLightHighlightOnMetalMatchesGgxAtItsPeak) {
  RAD_REQUIRE_GL();
  const double f0 = 0.9, roughness = 0.5, alpha = roughness * roughness;
  for (double scale : kScales) {
    SCOPED_TRACE(scale);
    LightScene s;
    s.scale = scale;
    const double intensity = 10 * scale * scale;
    s.light = {{"type", "point"}, {"intensity", intensity}};
    s.light_position = {0, 2, 0};  // at the camera
    s.floor_material = {{"pbrMetallicRoughness",
                         {{"baseColorFactor", {f0, f0, f0, 1}},
                          {"metallicFactor", 1},
                          {"roughnessFactor", roughness}}}};
    Result r = BakeAndTrace(s, "highlight", {});
    ASSERT_TRUE(r.tracer);
    ASSERT_TRUE(r.tracer->has_specular());
    // The centre pixels see the floor at normal incidence, lit at normal incidence: D = 1 /
    // (pi alpha²), G = 1, F = F0, cos = 1, E = I / d² (a metal has no diffuse term).
    const double want = f0 / (4 * kPi * alpha * alpha) * intensity / (4 * scale * scale);
    const int w = r.tracer->camera().width;
    for (int y : {w / 2 - 1, w / 2})
      for (int x : {w / 2 - 1, w / 2})
        EXPECT_NEAR(r.image[static_cast<size_t>(y) * w + x].g, want, 0.01 * want) << x << "," << y;
  }
}

}  // namespace
}  // namespace rad::testing
