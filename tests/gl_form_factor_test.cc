// Single hemicubes against closed-form configuration factors (Howell B-3; docs/references.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "testing/gl_fixture.h"
#include "testing/procedural.h"
#include "testing/test_scenes.h"

namespace rad::testing {
namespace {

// Howell B-3: point to a parallel rectangle a x b at distance c, normal through a corner.
double B3(double a, double b, double c) {
  const double x = a / c, y = b / c;
  return (x / std::sqrt(1 + x * x) * std::atan(y / std::sqrt(1 + x * x)) +
          y / std::sqrt(1 + y * y) * std::atan(x / std::sqrt(1 + y * y))) /
         (2 * kPi);
}

TEST(ClosedForms, B3CheckValues) {
  EXPECT_NEAR(B3(1, 1, 1), 0.1385316, 1e-7);
  EXPECT_NEAR(B3(1, 2, 1), 0.167375, 1e-6);
  EXPECT_NEAR(B3(2, 3, 1), 0.217575, 1e-6);
  EXPECT_NEAR(4 * B3(0.5, 0.5, 1), 0.239456, 1e-6);
}

// Receiver at the origin facing +z; emitter rectangle [0,a] x [0,b] at height c facing down,
// rotated by `rot` about z (B-3 is invariant under it); optional black blocker at height c/2
// hiding the emitter's x < a/2 half (as seen from the origin).
Scene RectangleScene(double a, double b, double c, double rot, bool blocker) {
  Scene s;
  const uint32_t recv = AddMaterial(&s, "receiver", vec3(0.5f), vec3(0.0f));
  const uint32_t light = AddMaterial(&s, "light", vec3(0.0f), vec3(1.0f));
  const uint32_t black = AddMaterial(&s, "blocker", vec3(0.0f), vec3(0.0f));
  const float cr = static_cast<float>(std::cos(rot)), sr = static_cast<float>(std::sin(rot));
  auto R = [&](double x, double y, double z) {
    return vec3(static_cast<float>(cr * x - sr * y), static_cast<float>(sr * x + cr * y),
                static_cast<float>(z));
  };
  AddQuadFacing(&s, R(-0.01, -0.01, 0), R(0.01, -0.01, 0), R(0.01, 0.01, 0), R(-0.01, 0.01, 0),
                vec3(0, 0, 1), recv);
  AddQuadFacing(&s, R(0, 0, c), R(a, 0, c), R(a, b, c), R(0, b, c), vec3(0, 0, 0), light);
  if (blocker) {
    // At height c/2, x in [-a, a/4] covers emitter points with x < a/2.
    AddQuadFacing(&s, R(-a, -b, c / 2), R(a / 4, -b, c / 2), R(a / 4, 2 * b, c / 2),
                  R(-a, 2 * b, c / 2), vec3(0, 0, 0), black);
  }
  Finish(&s);
  return s;
}

double GatherAtOrigin(const Scene& s, int n, bool analytic) {
  AtlasOptions ao;
  ao.texel_size = 0.01;
  auto atlas = BuildAtlas(s, ao);
  EXPECT_TRUE(atlas.ok()) << atlas.status();
  GlGathererOptions go;
  go.hemicube_resolution = n;
  go.analytic_direct = analytic;
  auto g = GlGatherer::Create(s, *atlas, go);
  EXPECT_TRUE(g.ok()) << g.status();
  std::vector<GatherValue> out;
  EXPECT_TRUE((*g)->Gather({GatherPoint{vec3(0.0f), vec3(0, 0, 1)}}, &out).ok());
  EXPECT_EQ(out[0].h.r, out[0].h.g);
  return out[0].h.r;
}

struct Case {
  double a, b, c;
};
const Case kCases[] = {{1, 1, 1}, {1, 2, 1}, {2, 3, 1}, {0.3, 0.2, 1}};

TEST(HemicubeFormFactor, PlainHemicubeConvergesWithResolution) {
  RAD_REQUIRE_GL();
  // Relative error bounds per resolution, for large patches (the first three cases) and a
  // small one (0.3 x 0.2 at distance 1, a few pixels at N = 16: aliasing dominates). About
  // twice the errors measured on llvmpipe (docs/accuracy.md lists them).
  const int kN[] = {16, 32, 64, 128, 256};
  const double kLarge[] = {0.06, 0.006, 0.002, 0.002, 0.0015};
  const double kSmall[] = {0.1, 0.08, 0.015, 0.01, 0.004};
  for (size_t c = 0; c < std::size(kCases); ++c) {
    const Case& k = kCases[c];
    const double exact = B3(k.a, k.b, k.c);
    for (size_t i = 0; i < std::size(kN); ++i) {
      const double got = GatherAtOrigin(RectangleScene(k.a, k.b, k.c, 0.3, false), kN[i], false);
      const double err = std::fabs(got - exact) / exact;
      std::printf("plain hemicube: a=%g b=%g c=%g N=%d F=%.7f exact=%.7f rel_err=%.2e\n", k.a, k.b,
                  k.c, kN[i], got, exact, err);
      EXPECT_LT(err, c < 3 ? kLarge[i] : kSmall[i])
          << "a=" << k.a << " b=" << k.b << " N=" << kN[i];
    }
  }
}

TEST(HemicubeFormFactor, AnalyticDirectIsExactWhenUnoccluded) {
  RAD_REQUIRE_GL();
  for (const Case& k : kCases) {
    for (int n : {16, 64}) {
      const double exact = B3(k.a, k.b, k.c);
      EXPECT_NEAR(GatherAtOrigin(RectangleScene(k.a, k.b, k.c, 0.3, false), n, true), exact,
                  1e-5 * exact)
          << "a=" << k.a << " b=" << k.b << " N=" << n;
    }
  }
}

TEST(HemicubeFormFactor, PartialOcclusion) {
  RAD_REQUIRE_GL();
  // Visible part [a/2, a] x [0, b]: B3(a, b) - B3(a/2, b).
  for (const Case& k : {Case{1, 1, 1}, Case{2, 3, 1}}) {
    const double exact = B3(k.a, k.b, k.c) - B3(k.a / 2, k.b, k.c);
    for (bool analytic : {false, true}) {
      const double got = GatherAtOrigin(RectangleScene(k.a, k.b, k.c, 0.3, true), 128, analytic);
      EXPECT_NEAR(got, exact, 0.01 * exact) << "a=" << k.a << " analytic=" << analytic;
    }
  }
}

TEST(HemicubeFormFactor, WeightsSumToOne) {
  RAD_REQUIRE_GL();
  // An emitter enclosing the whole hemisphere (the furnace's first gather): H = Le exactly.
  for (int n : {8, 64, 256}) {
    Scene s = FurnaceCube(1, 0.5f, 1.0f);
    AtlasOptions ao;
    ao.texel_size = 0.25;
    auto atlas = BuildAtlas(s, ao);
    ASSERT_TRUE(atlas.ok());
    GlGathererOptions go;
    go.hemicube_resolution = n;
    go.analytic_direct = false;
    auto g = GlGatherer::Create(s, *atlas, go);
    ASSERT_TRUE(g.ok()) << g.status();
    std::vector<GatherValue> out;
    ASSERT_TRUE((*g)->Gather({GatherPoint{vec3(0.5f, 0.0f, 0.5f), vec3(0, 1, 0)},
                              GatherPoint{vec3(0.01f, 0.0f, 0.02f), vec3(0, 1, 0)}},
                             &out)
                    .ok());
    for (const GatherValue& v : out) {
      EXPECT_NEAR(v.h.r, 1.0, 2e-7) << "N=" << n;
      EXPECT_LE(v.h.r, 1.0f + 2e-7f);
      EXPECT_EQ(v.backface, 0.0f);
    }
  }
}

// The points gathered with `go` as given (culling on) and again with culling off.
void GatherCulledAndNot(const Scene& s, const Atlas& atlas, const std::vector<GatherPoint>& pts,
                        GlGathererOptions go, std::vector<GatherValue>* culled,
                        std::vector<GatherValue>* full, GlGathererStats* culled_stats,
                        GlGathererStats* full_stats) {
  go.cull = true;
  auto g1 = GlGatherer::Create(s, atlas, go);
  ASSERT_TRUE(g1.ok()) << g1.status();
  ASSERT_TRUE((*g1)->Gather(pts, culled).ok());
  *culled_stats = (*g1)->stats();
  go.cull = false;
  auto g2 = GlGatherer::Create(s, atlas, go);
  ASSERT_TRUE(g2.ok()) << g2.status();
  ASSERT_TRUE((*g2)->Gather(pts, full).ok());
  *full_stats = (*g2)->stats();
}

TEST(Culling, ChunksOutsideAFaceAreSkippedWithoutChangingTheResult) {
  RAD_REQUIRE_GL();
  // A room of finely tessellated walls (4800 triangles, ~38 chunks) and a light.
  Scene s;
  const uint32_t wall = AddMaterial(&s, "wall", vec3(0.6f), vec3(0.0f));
  const uint32_t light = AddMaterial(&s, "light", vec3(0.0f), vec3(5.0f));
  const int k = 20;
  const vec3 c(0.5f);
  for (int axis = 0; axis < 3; ++axis)
    for (float side : {0.0f, 1.0f})
      for (int i = 0; i < k; ++i)
        for (int j = 0; j < k; ++j) {
          auto p = [&](float u, float v) {
            vec3 q;
            q[axis] = side;
            q[(axis + 1) % 3] = u;
            q[(axis + 2) % 3] = v;
            return q;
          };
          const float u0 = float(i) / k, u1 = float(i + 1) / k, v0 = float(j) / k,
                      v1 = float(j + 1) / k;
          AddQuadFacing(&s, p(u0, v0), p(u1, v0), p(u1, v1), p(u0, v1), c, wall);
        }
  AddQuadFacing(&s, {0.4f, 0.99f, 0.4f}, {0.6f, 0.99f, 0.4f}, {0.6f, 0.99f, 0.6f},
                {0.4f, 0.99f, 0.6f}, c, light);
  Finish(&s);
  AtlasOptions ao;
  ao.texel_size = 0.05;
  auto atlas = BuildAtlas(s, ao);
  ASSERT_TRUE(atlas.ok());
  std::vector<GatherPoint> pts;
  for (int i = 0; i < 40; ++i)
    pts.push_back({atlas->texels[i * 97 % atlas->texels.size()].position,
                   atlas->texels[i * 97 % atlas->texels.size()].normal});
  std::vector<GatherValue> culled, full;
  GlGathererOptions go;
  go.hemicube_resolution = 32;
  GlGathererStats st1, st2;
  ASSERT_NO_FATAL_FAILURE(GatherCulledAndNot(s, *atlas, pts, go, &culled, &full, &st1, &st2));
  EXPECT_GT(st1.chunks_culled, st1.chunks_drawn / 2);
  EXPECT_EQ(st2.chunks_culled, 0);
  for (size_t i = 0; i < pts.size(); ++i) {
    EXPECT_EQ(culled[i].h, full[i].h) << i;
    EXPECT_EQ(culled[i].backface, full[i].backface) << i;
  }
  std::printf("culling: drawn %lld culled %lld chunks\n", static_cast<long long>(st1.chunks_drawn),
              static_cast<long long>(st1.chunks_culled));
}

// `object` (grey) over a grey floor 2 x 2 at y = 0, under a 0.4 x 0.4 light at y = 1.2.
Scene OverFloorUnderLight(const std::vector<vec3>& object) {
  Scene s;
  const uint32_t grey = AddMaterial(&s, "grey", vec3(0.6f), vec3(0.0f));
  const uint32_t light = AddMaterial(&s, "light", vec3(0.0f), vec3(5.0f));
  AddTriangles(&s, object, grey);
  AddQuad(&s, vec3(-1, 0, -1), vec3(-1, 0, 1), vec3(1, 0, 1), vec3(1, 0, -1), grey);
  AddQuadFacing(&s, {-0.2f, 1.2f, -0.2f}, {0.2f, 1.2f, -0.2f}, {0.2f, 1.2f, 0.2f},
                {-0.2f, 1.2f, 0.2f}, vec3(0.0f), light);
  Finish(&s);
  return s;
}

// 10,000 small random triangles (sub-pixel to a few pixels at N = 32) over a floor, under a
// light, and 40 texels of the floor to gather.
struct SoupOverFloor {
  Scene scene;
  Atlas atlas;
  std::vector<GatherPoint> points;
};
void MakeSoupOverFloor(SoupOverFloor* out) {
  std::vector<vec3> soup = RandomTriangles(10000, 0.04f, 5);
  for (vec3& p : soup) p = vec3(-0.5f, 0.2f, -0.5f) + p * vec3(1.0f, 0.5f, 1.0f);
  out->scene = OverFloorUnderLight(soup);
  AtlasOptions ao;
  ao.texel_size = 0.1;
  auto atlas = BuildAtlas(out->scene, ao);
  ASSERT_TRUE(atlas.ok());
  out->atlas = *std::move(atlas);
  const Atlas& a = out->atlas;
  for (size_t i = 0; i < a.texels.size() && out->points.size() < 40; ++i)
    if (a.texels[i].normal.y > 0.99f && a.texels[i].position.y == 0.0f)
      out->points.push_back({a.texels[i].position, a.texels[i].normal, static_cast<uint32_t>(i)});
  ASSERT_EQ(out->points.size(), 40u);
}

TEST(Culling, TrianglesCoveringNoPixelCentreAreSkippedWithoutChangingTheResult) {
  RAD_REQUIRE_GL();
  // Most of the soup covers no pixel centre of a face and is not submitted
  // (core/bake/hemicube.h, FacePixelTest); drawing everything gives the same bits, shaded and
  // captured.
  SoupOverFloor c;
  ASSERT_NO_FATAL_FAILURE(MakeSoupOverFloor(&c));
  for (bool transport : {false, true}) {
    GlGathererOptions go;
    go.hemicube_resolution = 32;
    go.transport = transport;
    go.transport_memory_bytes = transport ? int64_t{1} << 28 : 0;
    std::vector<GatherValue> culled, full;
    GlGathererStats st, unculled;
    ASSERT_NO_FATAL_FAILURE(
        GatherCulledAndNot(c.scene, c.atlas, c.points, go, &culled, &full, &st, &unculled));
    std::printf("pixel test (%s): %lld triangles drawn, %lld covering no pixel centre\n",
                transport ? "capture" : "shade", static_cast<long long>(st.triangles_drawn),
                static_cast<long long>(st.triangles_no_pixel));
    EXPECT_GT(st.triangles_no_pixel, 2 * st.triangles_drawn);
    EXPECT_EQ(unculled.triangles_no_pixel, 0);
    for (size_t i = 0; i < c.points.size(); ++i) {
      EXPECT_EQ(culled[i].h, full[i].h) << i;
      EXPECT_EQ(culled[i].backface, full[i].backface) << i;
    }
  }
}

TEST(Culling, ThePlanIsTheSameForAnyNumberOfPlanningThreadsAndStreamSize) {
  RAD_REQUIRE_GL();
  // Batches of 24 and 16 hemicubes: planned in one share each, or in three and two (shares of
  // at least 8, worker/bake/gl_gatherer.cc); and with an index stream too small for any face,
  // so that every face draws its selection's static ranges (no pixel test): the same values.
  SoupOverFloor c;
  ASSERT_NO_FATAL_FAILURE(MakeSoupOverFloor(&c));
  std::vector<GatherValue> values[3];
  GlGathererStats stats[3];
  for (int k = 0; k < 3; ++k) {
    GlGathererOptions go;
    go.hemicube_resolution = 32;
    go.batch_size = 24;
    go.planning_threads = k == 0 ? 1 : k == 1 ? 3 : 2;
    go.index_stream_bytes = k == 2 ? 4 : 0;
    auto g = GlGatherer::Create(c.scene, c.atlas, go);
    ASSERT_TRUE(g.ok()) << g.status();
    ASSERT_TRUE((*g)->Gather(c.points, &values[k]).ok());
    stats[k] = (*g)->stats();
  }
  EXPECT_EQ(stats[0].triangles_drawn, stats[1].triangles_drawn);
  EXPECT_EQ(stats[0].triangles_no_pixel, stats[1].triangles_no_pixel);
  EXPECT_EQ(stats[0].chunks_drawn, stats[1].chunks_drawn);
  EXPECT_GT(stats[0].triangles_no_pixel, 0);
  EXPECT_EQ(stats[2].triangles_no_pixel, 0);
  EXPECT_EQ(stats[2].triangles_drawn, stats[0].triangles_drawn + stats[0].triangles_no_pixel);
  for (int k = 1; k < 3; ++k)
    for (size_t i = 0; i < c.points.size(); ++i) {
      EXPECT_EQ(values[0][i].h, values[k][i].h) << k << " " << i;
      EXPECT_EQ(values[0][i].backface, values[k][i].backface) << k << " " << i;
    }
}

}  // namespace
// The hidden test (core/bake/gather_cull.h) drops the back faces of a closed mesh and what lies
// below each hemicube's base plane. Values stay those of drawing everything, but for pixels
// where a back face won a depth test against the front face in front of it near a silhouette
// (drawing everything, back faces are depth-tested like any other triangle; measured: a few
// texels in 10^4, by up to 0.13%).
TEST(Culling, HiddenBackFacesOfAClosedMeshChangeNoValue) {
  RAD_REQUIRE_GL();
  const Scene s = OverFloorUnderLight(Icosphere(4, 0.3f, vec3(0.0f, 0.35f, 0.0f)));
  AtlasOptions ao;
  ao.texel_size = 0.05;
  auto atlas = BuildAtlas(s, ao);
  ASSERT_TRUE(atlas.ok());
  std::vector<GatherPoint> pts;
  for (size_t i = 0; i < atlas->texels.size(); i += 7)
    pts.push_back({atlas->texels[i].position, atlas->texels[i].normal, static_cast<uint32_t>(i)});
  std::vector<GatherValue> culled, full;
  GlGathererOptions go;
  go.hemicube_resolution = 32;
  go.lod_pixels = 0;
  GlGathererStats st, unculled;
  ASSERT_NO_FATAL_FAILURE(GatherCulledAndNot(s, *atlas, pts, go, &culled, &full, &st, &unculled));
  // A convex ball: texels on it see none of it, and from the floor its far side is hidden.
  EXPECT_GT(st.triangles_hidden, st.triangles_drawn);
  double worst = 0, sum = 0, ref = 0;
  for (size_t i = 0; i < pts.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const double d = std::fabs(static_cast<double>(culled[i].h[c]) - full[i].h[c]);
      worst = std::max(worst, d / std::max(1e-6, static_cast<double>(full[i].h[c])));
      sum += d;
      ref += full[i].h[c];
    }
  std::printf("hidden: %lld triangles hidden, %lld drawn; worst %.2e, mean %.2e relative\n",
              static_cast<long long>(st.triangles_hidden),
              static_cast<long long>(st.triangles_drawn), worst, sum / ref);
  EXPECT_LT(worst, 2e-3);
  EXPECT_LT(sum / ref, 1e-5);
}

}  // namespace rad::testing
