// The sky (job spec `environment`) against closed forms, baked and traced
// (testing/light_scenes.h): a uniform sky over an open floor (H = L) and beside a black wall
// (H = L (1 - F_wall), F from Lambert's contour integral), at scales 1e-3, 1 and 1e4; an
// equirectangular map's orientation (docs/materials.md, "Sky") from the cosine-weighted
// means of a linear sky over three hemispheres, and the image background.
#include <cmath>

#include <gtest/gtest.h>

#include "core/trace/ray.h"
#include "testing/gl_fixture.h"
#include "testing/light_scenes.h"

namespace rad::testing {
namespace {

using json = nlohmann::json;

// A uniform sky of radiance L: an open floor sees all of it (H = L); beside a black wall the
// floor sees H = L (1 - F_wall); the tracer's pixels read Kd x H.
TEST(Sky, UniformSkyOverAnOpenFloorAndBesideABlackWall) {
  RAD_REQUIRE_GL();
  const double sky = 2;
  for (double scale : kScales) {
    SCOPED_TRACE(scale);
    LightScene open;
    open.scale = scale;
    open.environment = {{"radiance", {sky, sky, sky}}};
    Result r = BakeAndTrace(open, "sky_open", {{0.3, 0, 0.2}});
    auto flat = [&](const dvec3&) { return sky; };
    EXPECT_GT(ExpectTexels(r, flat, sky), 1500);
    ASSERT_EQ(r.bake.probes.size(), 1u);
    EXPECT_NEAR(r.bake.probes[0].irradiance.g, kPi * sky, 1e-3 * kPi * sky);
    ExpectPixels(r, scale, flat, 0.5, sky, 0.002);
    EXPECT_NE(r.bake.solve.stop_reason, "no_emitters");
    EXPECT_EQ(r.bake.report["scene"]["environment"], "uniform");

    // The wall at x = 1: 0 <= y <= 1, |z| <= 1, facing the floor (-x), black.
    LightScene walled = open;
    walled.hemicube = 64;
    walled.quads.push_back({{{1, 0, -1}, {1, 0, 1}, {1, 1, 1}, {1, 1, -1}}, 1});
    const std::vector<dvec3> wall = {dvec3(1, 0, -1) * scale, dvec3(1, 0, 1) * scale,
                                     dvec3(1, 1, 1) * scale, dvec3(1, 1, -1) * scale};
    auto h = [&](const dvec3& p) { return sky * (1 - PolygonFormFactor(p, {0, 1, 0}, wall)); };
    // Texels within 1.5 texels of the wall's foot are left out (the hemicube's near plane).
    auto at_wall = [&](const dvec3& p) { return p.x > (1 - 0.075) * scale; };
    Result w = BakeAndTrace(walled, "sky_wall", {});
    // What the sky contributes is as good as the hemicube's view of the wall's edges (nothing
    // analytic corrects it): at N = 64 measured within 0.75% of L (about 2% of F), rms
    // 0.1-0.3%; the bound is 1% of L.
    auto hemicube = [&](const dvec3&) { return 0.01 * sky; };
    EXPECT_GT(ExpectTexels(w, h, sky, at_wall, hemicube), 1400);
    // The closed form's range here: F from 0.03 (far corner) to 0.45 (at the wall).
    EXPECT_LT(h(dvec3(0.9, 0, 0) * scale), 0.6 * sky);
    ExpectPixels(w, scale, h, 0.5, sky, 0.01);
  }
}

// An equirectangular map of L(d) = 1 + 0.5 d.y + 0.3 d.x (128 x 64, written in the documented
// orientation: top row up, centre column +X, u towards +Z). Cosine-weighted over a hemisphere
// around n, the linear terms give 2/3 of their component along n: an up-facing floor reads
// H = 1 + 0.5 (2/3), quads facing +x and -x read 1 +- 0.3 (2/3); the image background reads
// L in each pixel's direction.
TEST(Sky, EquirectangularMapIsOrientedAsDocumented) {
  RAD_REQUIRE_GL();
  RgbImage map{128, 64, {}};
  auto sky = [](const dvec3& d) { return 1 + 0.5 * d.y + 0.3 * d.x; };
  for (int row = 0; row < map.height; ++row)
    for (int col = 0; col < map.width; ++col) {
      const double theta = kPi * (row + 0.5) / map.height;           // from +Y
      const double phi = 2 * kPi * ((col + 0.5) / map.width - 0.5);  // from +X towards +Z
      const dvec3 d(std::sin(theta) * std::cos(phi), std::cos(theta),
                    std::sin(theta) * std::sin(phi));
      map.pixels.push_back(vec3(static_cast<float>(sky(d))));
    }
  LightScene floor;
  floor.environment = {{"map", "sky.exr"}, {"scale", 1}};
  floor.sky_map = map;
  Result r = BakeAndTrace(floor, "sky_map_floor", {});
  int checked = 0;
  for (size_t i = 0; i < r.bake.bake.atlas.texels.size(); ++i, ++checked)
    EXPECT_NEAR(r.bake.solve.h[i].g, 1 + 0.5 * 2 / 3, 2e-3) << i;
  EXPECT_GT(checked, 1500);

  // Two quads back to back in the plane x = 0 (each sees only its own half-space; from the
  // camera above they are edge-on).
  LightScene sides = floor;
  sides.quads = {{{{0, -0.5, -0.5}, {0, -0.5, 0.5}, {0, 0.5, 0.5}, {0, 0.5, -0.5}}, 0},   // -x
                 {{{0, -0.5, -0.5}, {0, 0.5, -0.5}, {0, 0.5, 0.5}, {0, -0.5, 0.5}}, 0}};  // +x
  Result q = BakeAndTrace(sides, "sky_map_sides", {});
  int plus = 0, minus = 0;
  for (size_t i = 0; i < q.bake.bake.atlas.texels.size(); ++i) {
    const float nx = q.bake.bake.atlas.texels[i].normal.x;
    EXPECT_NEAR(q.bake.solve.h[i].g, 1 + 0.3 * 2 / 3 * nx, 2e-3) << i << " nx " << nx;
    (nx > 0 ? plus : minus)++;
  }
  EXPECT_GT(plus, 300);
  EXPECT_GT(minus, 300);
  // Background pixels (no ray within half a pixel of the pixel's square hits a quad; the
  // quads are seen edge-on): the map in the pixel's direction, except within two map rows of
  // the nadir (the image's centre), where the bottom row's clamped texels stand for every
  // direction (0.3 sin(2.8 deg) = 1.5% of L there).
  ASSERT_TRUE(q.tracer);
  const PinholeCamera& cam = q.tracer->camera();
  int background = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      double want = 0;
      bool hits = false;
      for (int sy = 0; sy < 8; ++sy)
        for (int sx = 0; sx < 8; ++sx) {
          const Ray ray = cam.Generate(x + (sx + 0.5f) / 8, y + (sy + 0.5f) / 8);
          const Ray wide =
              cam.Generate(x - 0.5f + 2 * (sx + 0.5f) / 8, y - 0.5f + 2 * (sy + 0.5f) / 8);
          hits |= q.tracer->octree().Intersect(wide).Valid() ||
                  glm::normalize(ray.dir).y < -std::cos(2 * kPi / map.height);
          want += sky(glm::normalize(dvec3(ray.dir))) / 64;
        }
      if (hits) continue;
      ++background;
      EXPECT_NEAR(q.image[static_cast<size_t>(y) * cam.width + x].g, want, 0.01 * want)
          << x << "," << y;
    }
  EXPECT_GT(background, 1500);
}

}  // namespace
}  // namespace rad::testing
