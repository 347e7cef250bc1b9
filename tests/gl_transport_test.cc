// Transport rows (core/bake/transport.h) on llvmpipe against the hemicube that shades every
// pass: the same values to float rounding, untextured and textured; later passes render no
// hemicube; the memory budget changes time, never values; a relight (other Ke and Kd, the
// same rows) renders nothing and gives what a fresh bake of the edited scene gives.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include <gtest/gtest.h>

#include "core/scene/scene_loader.h"
#include "testing/gl_fixture.h"
#include "testing/test_scenes.h"

namespace rad::testing {
namespace {

Scene Cornell() {
  auto s = LoadScene(std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.obj");
  EXPECT_TRUE(s.ok()) << s.status();
  return *std::move(s);
}

// The Cornell box with a 4 x 4 checker of two albedos on the floor (uv0 from x and z).
Scene TexturedCornell() {
  Scene s = Cornell();
  Texture t;
  t.path = "checker";
  t.width = t.height = 4;
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x)
      t.texels.push_back((x + y) % 2 ? vec3(1.0f) : vec3(0.2f, 0.5f, 0.9f));
  s.textures.push_back(t);
  Material floor = s.materials[s.material[0]];
  floor.name = "checker floor";
  floor.kd_texture = 0;
  s.materials.push_back(floor);
  for (size_t tri = 0; tri < s.TriangleCount(); ++tri) {
    bool on_floor = true;
    for (int k = 0; k < 3; ++k) on_floor &= std::fabs(s.positions[3 * tri + k].y) < 1e-3f;
    if (!on_floor) continue;
    s.material[tri] = static_cast<uint32_t>(s.materials.size() - 1);
    for (int k = 0; k < 3; ++k)
      s.uv0[3 * tri + k] = vec2(s.positions[3 * tri + k].x, s.positions[3 * tri + k].z) / 555.0f;
  }
  return s;
}

BakeSettings Settings(int transport_mb) {
  BakeSettings b;
  b.texel_size = 20;
  b.hemicube_resolution = 32;
  b.max_passes = 4;
  b.tolerance = 0;
  b.interpolation_threshold = 0;  // every texel every pass
  b.adaptive_step = 1;
  b.transport_memory_mb = transport_mb;
  return b;
}

// Largest difference between two bakes' texels, relative to the larger of the two values
// (floored at 1e-3 of the brightest texel, so near-black texels do not dominate).
double MaxRelativeDifference(const SolveResult& a, const SolveResult& b) {
  float top = 0;
  for (const vec3& v : a.h) top = std::max({top, v.r, v.g, v.b});
  double worst = 0;
  for (size_t i = 0; i < a.h.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const double d = std::fabs(a.h[i][c] - b.h[i][c]);
      worst =
          std::max(worst, d / std::max({std::fabs(a.h[i][c]), std::fabs(b.h[i][c]), 1e-3f * top}));
    }
  return worst;
}

TEST(Transport, AgreesWithShadingEveryPassAndRendersOnlyInPassOne) {
  RAD_REQUIRE_GL();
  const Scene s = Cornell();
  const Baked shaded = Bake(s, Settings(0));
  const Baked rows = Bake(s, Settings(4096));
  ASSERT_EQ(shaded.result.h.size(), rows.result.h.size());
  const double diff = MaxRelativeDifference(shaded.result, rows.result);
  std::printf("transport vs shading: max relative difference %.3g over %zu texels, %d passes\n",
              diff, rows.result.h.size(), static_cast<int>(rows.result.passes.size()));
  // The rows' weights packed to 17 mantissa bits (truncated with error diffusion,
  // core/bake/transport.h) and float rounding (sums in another order), not a different
  // estimate: 5.4e-6 measured (2.3e-7 with float weights).
  EXPECT_LT(diff, 2e-5);
  ASSERT_EQ(rows.result.passes.size(), 4u);
  EXPECT_EQ(rows.result.passes[0].rendered, rows.result.passes[0].gathered);
  for (size_t p = 1; p < rows.result.passes.size(); ++p)
    EXPECT_EQ(rows.result.passes[p].rendered, 0) << "pass " << p + 1;
  EXPECT_EQ(rows.stats.rows_not_kept, 0);
  EXPECT_GT(rows.stats.rows_kept, 0);
  // Shading renders every gather.
  for (const PassStats& p : shaded.result.passes) EXPECT_EQ(p.rendered, p.gathered);
}

// Two emitting materials, the second a quad hung under the ceiling's light and facing down: from
// the floor it hides part of the light, so the capture's pass of the emitters alone (which has a
// depth buffer only with several emitting materials) must keep the nearest one at each pixel,
// as the shading pass does, or their direct terms differ.
TEST(Transport, TwoEmittingMaterialsAgreeWithShading) {
  RAD_REQUIRE_GL();
  Scene s = Cornell();
  const uint32_t second = AddMaterial(&s, "second light", vec3(0.5f), vec3(3.0f, 6.0f, 9.0f));
  AddQuadFacing(&s, {230, 500, 240}, {330, 500, 240}, {330, 500, 320}, {230, 500, 320},
                {278, 0, 280}, second);
  // The quad's triangles first: drawn before the light it hides, so that the last one drawn
  // is not always the nearest (without the depth buffer the farther light would win).
  ASSERT_TRUE(s.uv1.empty());
  auto to_front = [](auto& v, size_t n) { std::rotate(v.rbegin(), v.rbegin() + n, v.rend()); };
  to_front(s.positions, 6);
  to_front(s.normals, 6);
  to_front(s.uv0, 6);
  to_front(s.material, 2);
  Finish(&s);
  int emitting = 0;
  for (const Material& m : s.materials) emitting += m.Emissive() ? 1 : 0;
  ASSERT_EQ(emitting, 2);
  const Baked shaded = Bake(s, Settings(0));
  const Baked rows = Bake(s, Settings(4096));
  const double diff = MaxRelativeDifference(shaded.result, rows.result);
  std::printf("two emitting materials: max relative difference %.3g\n", diff);
  EXPECT_LT(diff, 2e-5);
  // The second light shows: the bake differs from the same scene with the quad dark.
  Scene dark = s;
  dark.materials[second].ke = vec3(0.0f);
  const Baked dark_bake = Bake(dark, Settings(4096));
  ASSERT_EQ(dark_bake.result.h.size(), rows.result.h.size());
  EXPECT_GT(MaxRelativeDifference(dark_bake.result, rows.result), 0.05);
}

TEST(Transport, TexturedAlbedoAgreesWithShading) {
  RAD_REQUIRE_GL();
  const Scene s = TexturedCornell();
  const Baked shaded = Bake(s, Settings(0));
  const Baked rows = Bake(s, Settings(4096));
  const double diff = MaxRelativeDifference(shaded.result, rows.result);
  std::printf("textured: max relative difference %.3g\n", diff);
  EXPECT_LT(diff, 2e-5);
  // The checker shows: the floor's texels differ (the texture is really sampled).
  const Baked plain = Bake(Cornell(), Settings(4096));
  EXPECT_GT(MaxRelativeDifference(plain.result, rows.result), 0.05);
}

TEST(Transport, MemoryBudgetChangesTimeNotValues) {
  RAD_REQUIRE_GL();
  const Scene s = Cornell();
  const Baked all = Bake(s, Settings(4096));
  const Baked some = Bake(s, Settings(1));  // 1 MiB: most rows are captured again each pass
  EXPECT_GT(some.stats.rows_not_kept, 0);
  EXPECT_GT(some.stats.hemicubes, all.stats.hemicubes);
  EXPECT_LE(some.stats.transport_bytes, 1 << 20);
  ASSERT_EQ(all.result.lightmap.texels.size(), some.result.lightmap.texels.size());
  EXPECT_EQ(std::memcmp(all.result.lightmap.texels.data(), some.result.lightmap.texels.data(),
                        all.result.lightmap.texels.size() * sizeof(vec3)),
            0);
}

// The capture's codes are R8UI below 2^8 - 2 materials, R16UI below 2^16 - 2, R32UI from there
// on: with 300 or 70,000 unused materials ahead of the box's own (whose indices then need the
// wider codes) the bake must give the same bits as the box's (R8UI codes).
TEST(Transport, WideMaterialCodesGiveTheSameBits) {
  RAD_REQUIRE_GL();
  const Scene s = Cornell();
  ASSERT_LT(s.materials.size(), 0xfeu);
  const Baked narrow_bake = Bake(s, Settings(4096));
  EXPECT_GT(narrow_bake.stats.rows_kept, 0);
  for (const uint32_t unused_count : {300u, 70000u}) {
    Scene wide = s;
    wide.materials.clear();
    Material unused = s.materials[0];
    for (uint32_t i = 0; i < unused_count; ++i) {
      unused.name = "unused " + std::to_string(i);
      wide.materials.push_back(unused);
    }
    wide.materials.insert(wide.materials.end(), s.materials.begin(), s.materials.end());
    for (uint32_t& m : wide.material) m += unused_count;
    const Baked wide_bake = Bake(wide, Settings(4096));
    EXPECT_EQ(narrow_bake.stats.rows_kept, wide_bake.stats.rows_kept) << unused_count;
    ASSERT_EQ(narrow_bake.result.lightmap.texels.size(), wide_bake.result.lightmap.texels.size());
    EXPECT_EQ(std::memcmp(narrow_bake.result.lightmap.texels.data(),
                          wide_bake.result.lightmap.texels.data(),
                          narrow_bake.result.lightmap.texels.size() * sizeof(vec3)),
              0)
        << unused_count << " unused materials";
  }
}

// Mean relative L1 difference of two bakes (all channels), as the solve's error estimate.
double RelativeL1(const SolveResult& a, const SolveResult& b) {
  double d = 0, n = 0;
  for (size_t i = 0; i < a.h.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      d += std::fabs(a.h[i][c] - b.h[i][c]);
      n += std::fabs(b.h[i][c]);
    }
  return d / n;
}

// The Cornell box with its light's Ke scaled per channel and, with `walls`, the red and green
// walls' albedo changed: what a user edits in the MTL between two bakes.
Scene Edited(vec3 light, bool walls) {
  Scene s = Cornell();
  for (Material& m : s.materials) {
    if (m.Emissive()) m.ke *= light;
    if (walls && (m.kd.r > 2 * m.kd.g || m.kd.g > 2 * m.kd.r)) m.kd = vec3(m.kd.b, m.kd.r, m.kd.g);
  }
  return s;
}

// Relight on one gatherer: bake, then Relight to an edited scene and solve again. A texel's
// value never depends on whether its row was kept, so the relit lightmap is bit-identical to a
// fresh bake of the edited scene. A light dimmed by a power of two scales every value exactly,
// so the adaptive grid and the stop rule decide alike and nothing is rendered; another colour
// (the residual sums all channels) or other albedos may tip the grid's decision at a few
// texels, which are captured.
TEST(Transport, RelightRendersNothingAndMatchesAFreshBakeOfTheEditedScene) {
  RAD_REQUIRE_GL();
  BakeSettings bs = Settings(4096);
  bs.tolerance = 1e-3;
  bs.max_passes = 16;
  bs.interpolation_threshold = 0.04;
  bs.adaptive_step = 4;
  auto prepared = PrepareBakeOf(Cornell(), bs);
  ASSERT_TRUE(prepared.ok()) << prepared.status();
  auto g = GlGatherer::Create(prepared->scene, prepared->atlas, GlGathererOptions::ForBake(bs));
  ASSERT_TRUE(g.ok()) << g.status();
  auto first = SolveRadiosity(prepared->scene, prepared->atlas, bs, g->get());
  ASSERT_TRUE(first.ok()) << first.status();
  const int64_t captured = (*g)->stats().hemicubes;
  struct Edit {
    const char* what;
    vec3 light;
    bool walls;
  };
  for (const Edit& e : {Edit{"light x 1/4", vec3(0.25f), false},
                        Edit{"light x (1, 0.6, 0.3), walls", vec3(1.0f, 0.6f, 0.3f), true}}) {
    auto edited = PrepareBakeOf(Edited(e.light, e.walls), bs);
    ASSERT_TRUE(edited.ok());
    ASSERT_EQ(TransportKey(edited->scene, edited->atlas, bs),
              TransportKey(prepared->scene, prepared->atlas, bs));
    ASSERT_TRUE((*g)->Relight(edited->scene).ok());
    const int64_t before = (*g)->stats().hemicubes;
    auto relit = SolveRadiosity(edited->scene, edited->atlas, bs, g->get());
    ASSERT_TRUE(relit.ok()) << relit.status();
    const int64_t rendered = (*g)->stats().hemicubes - before;
    const Baked fresh = Bake(edited->scene, bs);
    std::printf("relight (%s): %lld hemicubes rendered (first bake %lld), %zu passes\n", e.what,
                static_cast<long long>(rendered), static_cast<long long>(captured),
                relit->passes.size());
    if (!e.walls) {
      EXPECT_EQ(rendered, 0);
      for (size_t i = 0; i < relit->h.size(); ++i)
        ASSERT_EQ(relit->h[i], first->h[i] * e.light) << "texel " << i << ": linear in Ke";
    }
    EXPECT_LT(rendered, captured / 100);
    ASSERT_EQ(relit->lightmap.texels.size(), fresh.result.lightmap.texels.size());
    EXPECT_EQ(std::memcmp(relit->lightmap.texels.data(), fresh.result.lightmap.texels.data(),
                          relit->lightmap.texels.size() * sizeof(vec3)),
              0)
        << "relit != fresh bake of the edited scene";
    EXPECT_GT(RelativeL1(*first, fresh.result), 0.1) << "the edit shows";
  }
  // What rows depend on cannot be relit.
  Scene emits = Cornell();
  for (Material& m : emits.materials) m.ke = vec3(1.0f);
  EXPECT_EQ((*g)->Relight(emits).code(), absl::StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace rad::testing
