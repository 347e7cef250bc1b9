// Alpha masks and double-sided materials against closed forms, baked and traced
// (testing/light_scenes.h):
// - a sun straight down over a floor, under a black occluder whose alpha mask (a 1 x 16
//   texture: transparent rows 0-7, opaque 8-15, so the half with x < 0 is a hole) shadows
//   only its opaque half: lit texels H = E / pi, shadowed ones 0 (shadow rays through the
//   octree see the hole);
// - the same occluder under a uniform sky: the floor sees only the opaque half,
//   H = L (1 - F_opaque) (the hemicubes see through the hole);
// - the tracer sees the floor through the hole, Kd x H;
// - a double-sided quad modelled facing down, lit by a point light above: its mirrored copy
//   faces up, holds H = I cos / (pi d²) and is what the camera above sees.
#include <cmath>

#include <gtest/gtest.h>

#include "testing/gl_fixture.h"
#include "testing/light_scenes.h"

namespace rad::testing {
namespace {

using json = nlohmann::json;

constexpr double kOccY = 0.3, kOccHalf = 0.2;

// The occluder (material 1: black, alpha-masked by mask.png) over the grey floor.
LightScene MaskedOccluder(double scale) {
  LightScene s;
  s.scale = scale;
  s.quads.push_back(Horizontal(kOccHalf, kOccY, false, 1));  // faces down; v runs along +x
  s.other_material = {{"pbrMetallicRoughness",
                       {{"baseColorFactor", {0, 0, 0, 1}},
                        {"metallicFactor", 0},
                        {"baseColorTexture", {{"index", 0}}}}},
                      {"alphaMode", "MASK"},
                      {"alphaCutoff", 0.5}};
  s.extra = {{"images", {{{"uri", "mask.png"}}}},
             {"samplers", {{{"magFilter", 9729}, {"minFilter", 9729}}}},
             {"textures", {{{"source", 0}, {"sampler", 0}}}}};
  s.write_files = [](const std::string& dir) {
    std::vector<unsigned char> px(16 * 4, 255);
    for (int row = 0; row < 8; ++row) px[4 * row + 3] = 0;
    WriteRgbaPng(dir + "/mask.png", 1, 16, px);
  };
  return s;
}

TEST(AlphaMask, HolesLetTheSunAndTheSkyThroughAndTheCameraSeesThroughThem) {
  RAD_REQUIRE_GL();
  for (double scale : kScales) {
    SCOPED_TRACE(scale);
    // The sun straight down: the opaque half (x > 0) shadows [0, 0.2] x [-0.2, 0.2].
    LightScene sun = MaskedOccluder(scale);
    const double lux = 5, lit = lux / kPi;
    sun.light = {{"type", "directional"}, {"intensity", lux}};
    sun.light_position = {0, 1, 0};
    auto in_shadow = [&](const dvec3& p) {
      return p.x > 0 && p.x < kOccHalf * scale && std::fabs(p.z) < kOccHalf * scale;
    };
    auto h = [&](const dvec3& p) { return in_shadow(p) ? 0.0 : lit; };
    // 1.5 texels around the shadow's edges are left out (the texel grid, the mask's
    // bilinear edge at x = 0).
    auto near_edge = [&](const dvec3& p) {
      const double x = p.x / scale, z = p.z / scale, m = 0.075;
      const bool in_z = std::fabs(z)<kOccHalf + m, in_x = x> - m && x < kOccHalf + m;
      return (in_z && (std::fabs(x) < m || std::fabs(x - kOccHalf) < m)) ||
             (in_x && std::fabs(std::fabs(z) - kOccHalf) < m);
    };
    int shadowed = 0;
    auto count = [&](const dvec3& p) {
      if (near_edge(p)) return true;
      shadowed += in_shadow(p);
      return false;
    };
    Result r = BakeAndTrace(sun, "mask_sun", {});
    EXPECT_GT(ExpectTexels(r, h, lit, count), 1400);
    EXPECT_GE(shadowed, 3);  // about (0.2 - 0.15) x (0.4 - 0.15) / 0.05² = 5, by the grid
    // From above the camera sees the floor through the hole (x < 0 under the occluder) and
    // the occluder's opaque half from behind (black): pixels over the hole read Kd x H.
    auto hidden = [&](const dvec3& p) {
      const dvec3 cam(0, 2 * scale, 0);
      const dvec3 q =
          (cam + (p - cam) * ((2 - kOccY) / 2)) / scale;  // where it crosses the occluder
      const bool over = std::fabs(q.x) < kOccHalf + 0.05 && std::fabs(q.z) < kOccHalf + 0.05;
      return (over && q.x > -0.05) || near_edge(p);
    };
    ExpectPixels(r, scale, h, 0.5, lit, 0.002, hidden);

    // A uniform sky: the floor sees the occluder's opaque half only.
    LightScene sky = MaskedOccluder(scale);
    const double l = 2;
    sky.hemicube = 64;
    sky.environment = {{"radiance", {l, l, l}}};
    // Every texel gathered: what is measured is the mask, not adaptive sampling's
    // interpolation across the kink of the occluded sky (up to 2% of L here).
    sky.bake = {{"interpolation_threshold", 0}};
    const std::vector<dvec3> opaque = {
        dvec3(0, kOccY, -kOccHalf) * scale, dvec3(0, kOccY, kOccHalf) * scale,
        dvec3(kOccHalf, kOccY, kOccHalf) * scale, dvec3(kOccHalf, kOccY, -kOccHalf) * scale};
    auto hs = [&](const dvec3& p) { return l * (1 - PolygonFormFactor(p, {0, 1, 0}, opaque)); };
    // As for the wall in gl_sky_test.cc: the hemicube's view of the edges, within 1% of L.
    auto tol = [&](const dvec3&) { return 0.01 * l; };
    Result s = BakeAndTrace(sky, "mask_sky", {});
    EXPECT_GT(ExpectTexels(s, hs, l, nullptr, tol), 1500);
    // Under the hole's middle the closed form differs from the opaque occluder's by a lot:
    // the mask is what is measured.
    const dvec3 below_hole = dvec3(-0.1, 0, 0) * scale;
    const std::vector<dvec3> whole = {
        dvec3(-kOccHalf, kOccY, -kOccHalf) * scale, dvec3(-kOccHalf, kOccY, kOccHalf) * scale,
        dvec3(kOccHalf, kOccY, kOccHalf) * scale, dvec3(kOccHalf, kOccY, -kOccHalf) * scale};
    EXPECT_GT(hs(below_hole) - l * (1 - PolygonFormFactor(below_hole, {0, 1, 0}, whole)), 0.05 * l);
  }
}

TEST(DoubleSided, TheMirroredSideIsLitAndSeen) {
  RAD_REQUIRE_GL();
  for (double scale : kScales) {
    SCOPED_TRACE(scale);
    LightScene s;
    s.scale = scale;
    s.quads = {Horizontal(1, 0, false, 0)};  // modelled facing down
    s.floor_material["doubleSided"] = true;
    const double intensity = 10 * scale * scale;
    s.light = {{"type", "point"}, {"intensity", intensity}};
    s.light_position = {0.2, 0.5, -0.1};
    const auto h = PointLightOnFloor(s.light_position * scale, intensity);
    Result r = BakeAndTrace(s, "two_sided", {});
    // Two triangles in the file, four in the scene (the copies face up).
    EXPECT_EQ(r.bake.bake.scene.TriangleCount(), 4u);
    const double peak = intensity / (0.25 * scale * scale) / kPi;
    EXPECT_GT(ExpectTexels(r, h, peak), 1500);  // the texels facing up: the copies'
    int down = 0;
    for (size_t i = 0; i < r.bake.bake.atlas.texels.size(); ++i)
      if (r.bake.bake.atlas.texels[i].normal.y < -0.5f) {
        ++down;
        EXPECT_EQ(r.bake.solve.h[i], vec3(0.0f)) << i;  // nothing lights the underside
      }
    EXPECT_GT(down, 1500);
    ExpectPixels(r, scale, h, 0.5, peak, 0.002);
    EXPECT_EQ(r.tracer ? r.tracer->scene().TriangleCount() : 0u, 4u);  // not mirrored again
  }
}

}  // namespace
}  // namespace rad::testing
