// Whole bakes on llvmpipe against closed forms (docs/references.md): the white furnace, the inside
// of a sphere, parallel plates, the Cornell box's direct light; stability at extreme scales,
// emissions and albedos; slivers; sharding; adaptive sampling.
#include <algorithm>
#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

#include "core/bake/direct_light.h"
#include "core/bake/probes.h"
#include "core/scene/scene_loader.h"
#include "testing/gl_fixture.h"
#include "testing/test_scenes.h"

namespace rad::testing {
namespace {

BakeSettings Settings(double texel, int n, int passes, double tol, double interp = 0) {
  BakeSettings b;
  b.texel_size = texel;
  b.hemicube_resolution = n;
  b.max_passes = passes;
  b.tolerance = tol;
  b.interpolation_threshold = interp;
  b.adaptive_step = interp > 0 ? 4 : 1;
  return b;
}

void ExpectAllFinite(const SolveResult& r) {
  for (const vec3& v : r.lightmap.texels) ASSERT_TRUE(IsFinite(v));
  for (const PassStats& p : r.passes) {
    ASSERT_TRUE(std::isfinite(p.residual));
    ASSERT_TRUE(std::isfinite(p.estimated_error));
  }
}

// The closed form uses the albedo as the GPU sees it (a float), Le/(1 - rho).
double FurnaceH(float rho, float le) { return le / (1.0 - static_cast<double>(rho)); }

TEST(Furnace, PlainJacobiFollowsTheClosedFormPassByPass) {
  RAD_REQUIRE_GL();
  const float rho = 0.8f;
  BakeSettings b = Settings(0.25, 16, 6, 0);
  b.extrapolate = false;
  Baked k = Bake(FurnaceCube(1, rho, 1), b);
  ASSERT_EQ(k.result.passes.size(), 6u);
  // H_k = Le (1 - rho^k) / (1 - rho): residual_k = (H_k - H_{k-1}) / H_k.
  double prev_inc = 1e300;
  for (const PassStats& p : k.result.passes) {
    const double hk = (1 - std::pow(rho, p.pass)) / (1 - rho),
                 hk1 = (1 - std::pow(rho, p.pass - 1)) / (1 - rho);
    EXPECT_NEAR(p.residual, (hk - hk1) / hk, 1e-5) << "pass " << p.pass;
    const double inc = p.residual * hk;
    EXPECT_LT(inc, prev_inc);
    prev_inc = inc;
  }
  const double h6 = (1 - std::pow(rho, 6)) / (1 - rho);
  for (const vec3& v : k.result.h) EXPECT_NEAR(v.r, h6, 1e-5 * h6);
}

TEST(Furnace, ConvergesInFewPassesAndNeverExceedsTheClosedForm) {
  RAD_REQUIRE_GL();
  struct Case {
    float rho;
    int max_passes;
  };
  for (const Case c : {Case{0.5f, 30}, Case{0.9f, 30}, Case{0.99f, 60}, Case{0.999f, 200}}) {
    Baked k = Bake(FurnaceCube(1, c.rho, 1), Settings(0.25, 16, c.max_passes, 1e-6));
    ExpectAllFinite(k.result);
    const double exact = FurnaceH(c.rho, 1);
    // Float storage: a texel stored half an ulp high feeds every later pass, which the
    // furnace's gain 1 / (1 - rho) amplifies: up to 2^-24 / (1 - rho) over (6e-6 at 0.99).
    // The rows' packed weights never sum above their exact sums (core/bake/transport.h), yet
    // with them rho 0.99 ends 2.6e-6 over (float weights: under 1e-6 over), inside that floor.
    const double storage = std::max(1e-6, std::ldexp(1.0, -24) / (1 - c.rho));
    double worst = 0;
    for (const vec3& v : k.result.h) {
      EXPECT_LE(v.r, exact * (1 + storage)) << "rho=" << c.rho;
      worst = std::max(worst, std::fabs(v.r - exact) / exact);
    }
    std::printf("furnace rho=%g passes=%zu stop=%s max_rel_err=%.2e (plain Jacobi needs ~%.0f)\n",
                c.rho, k.result.passes.size(), k.result.stop_reason.c_str(), worst,
                std::log(1e-6) / std::log(c.rho));
    // Float32 lightmaps bound the accuracy at about 2^-23 / (1 - rho) (1.2e-4 at 0.999).
    const double floor = std::ldexp(1.0, -23) / (1 - c.rho);
    EXPECT_TRUE(k.result.stop_reason == "tolerance" || k.result.stop_reason == "precision_floor")
        << "rho=" << c.rho << " stop " << k.result.stop_reason;
    EXPECT_LT(worst, std::max(1e-5, 2 * floor)) << "rho=" << c.rho;
    if (c.rho == 0.9f) {
      EXPECT_LE(k.result.passes.size(), 16u);  // plain Jacobi: ~131
    }
  }
}

TEST(Furnace, ExtremeScalesAndEmission) {
  RAD_REQUIRE_GL();
  for (float scale : {1e-3f, 1.0f, 1e4f}) {
    for (float le : {1.0f, 1e6f}) {
      Baked k = Bake(FurnaceCube(scale, 0.9f, le), Settings(0.25 * scale, 16, 30, 1e-6));
      ExpectAllFinite(k.result);
      const double exact = FurnaceH(0.9f, le);
      for (const vec3& v : k.result.h) {
        ASSERT_NEAR(v.r, exact, 2e-5 * exact) << "scale=" << scale << " Le=" << le;
        ASSERT_LE(v.r, exact * (1 + 1e-6));
      }
    }
  }
}

// Form factor from point p (normal n) to the emitting triangles of `s`, by Monte Carlo over
// their areas (cos * cos / (pi r^2), a fixed pseudo-random sequence): an oracle independent of
// AnalyticDirectLight's closed form. Relative standard error ~1e-4 at texel sample points.
double MonteCarloEmitterFormFactor(const Scene& s, const dvec3& p, const dvec3& n) {
  uint64_t state = 0x9e3779b97f4a7c15ull;
  auto uniform = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * 0x1.0p-53;
  };
  double total = 0;
  for (size_t t = 0; t < s.TriangleCount(); ++t) {
    if (!s.materials[s.material[t]].Emissive()) continue;
    const dvec3 a = s.positions[3 * t], b = s.positions[3 * t + 1], c = s.positions[3 * t + 2];
    const dvec3 cr = glm::cross(b - a, c - a), nq = glm::normalize(cr);  // faces the centre
    constexpr int kSamples = 20000;
    double sum = 0;
    for (int k = 0; k < kSamples; ++k) {
      double u = uniform(), v = uniform();
      if (u + v > 1) u = 1 - u, v = 1 - v;
      const dvec3 d = a + u * (b - a) + v * (c - a) - p;
      const double r2 = glm::dot(d, d), r = std::sqrt(r2);
      sum += std::max(0.0, glm::dot(d, n) / r) * std::max(0.0, -glm::dot(d, nq) / r) / (kPi * r2);
    }
    total += 0.5 * glm::length(cr) * sum / kSamples;
  }
  return total;
}

TEST(Sphere, InteriorIrradianceIsTheFacetsDirectLightPlusUniformBounce) {
  RAD_REQUIRE_GL();
  // 30 degree cap, Le = 1, rho = 0.5: H = (A_e/A) Le / (1 - rho) = 0.133975 for a true sphere.
  // For the faceted sphere the closed form uses its own areas (same identity).
  Scene s = SphereInterior(24, 48, 1.0f, 30.0f, 0.5f, 1.0f);
  double area = 0, cap_area = 0;
  for (size_t t = 0; t < s.TriangleCount(); ++t) {
    area += s.Area(t);
    if (s.materials[s.material[t]].Emissive()) cap_area += s.Area(t);
  }
  const double uniform = cap_area / area, exact = uniform / (1 - 0.5);
  Baked k = Bake(s, Settings(0.08, 32, 40, 1e-5));
  ExpectAllFinite(k.result);
  // Area-weighted mean: each triangle's area shared among its texels by coverage (charts are
  // planar projections, so raw coverage under-counts tilted facets by up to 1 - cos 10deg).
  std::vector<double> cov(s.TriangleCount(), 0.0);
  for (const Texel& t : k.atlas.texels) cov[t.triangle] += t.coverage;
  // Pointwise, flat facets are not a sphere. From the cap's rim the cap is seen within 15
  // degrees of the horizon, so the facet normals' tilt against the sphere's (up to 3.75
  // degrees) changes a point's direct light by tens of percent: the exact direct term D(x) of
  // the faceted cap ranges over 0.78..1.26 x the sphere's uniform A_e/A. The bounce is
  // uniform to first order (every point sees the whole closed surface, whose outgoing
  // radiance rho H is nearly uniform), so each texel must read D(x) + rho * exact.
  const AnalyticDirectLight direct(s, 4096);
  ASSERT_TRUE(direct.enabled());
  double mean = 0, wsum = 0, worst = 0, far_lo = 1e30, far_hi = 0;
  size_t d_lo = 0, d_hi = 0;
  std::vector<double> d(k.atlas.texels.size());
  for (size_t i = 0; i < k.atlas.texels.size(); ++i) {
    const Texel& t = k.atlas.texels[i];
    const double h = k.result.h[i].r, w = t.coverage * s.Area(t.triangle) / cov[t.triangle];
    mean += w * h;
    wsum += w;
    d[i] = direct.At({t.position, t.normal}).r;
    if (d[i] < d[d_lo]) d_lo = i;
    if (d[i] > d[d_hi]) d_hi = i;
    worst = std::max(worst, std::fabs(h - (d[i] + 0.5 * exact)) / exact);
    if (t.position.y < -0.5f) {
      far_lo = std::min(far_lo, h);
      far_hi = std::max(far_hi, h);
    }
  }
  mean /= wsum;
  std::printf(
      "sphere: exact=%.6f (true sphere 0.133975) mean=%.6f, direct %.4f..%.4f x uniform, "
      "max |H - (D + rho exact)| = %.4f exact, y<-0.5: %.6f..%.6f, passes=%zu\n",
      exact, mean, d[d_lo] / uniform, d[d_hi] / uniform, worst, far_lo, far_hi,
      k.result.passes.size());
  // Closed-scene identity: the area mean is exact for any closed shape of uniform albedo.
  // Measured -0.45% (texel sample points vs area weights on 10-degree charts).
  EXPECT_NEAR(mean, exact, 0.01 * exact);
  EXPECT_NEAR(exact, 0.133975, 0.02 * 0.133975);
  // Measured 0.20%..0.35% (all below: the bounce is 0.45% low, as the mean).
  EXPECT_LT(worst, 0.01);
  // The direct term's reference is the closed form; check it against Monte Carlo at the
  // texels where the facets move it most (the cap's rim and the wall beside it).
  for (size_t i : {d_lo, d_hi}) {
    const Texel& t = k.atlas.texels[i];
    const double mc = MonteCarloEmitterFormFactor(s, dvec3(t.position), dvec3(t.normal));
    EXPECT_NEAR(d[i], mc, 2e-3 * mc) << "texel " << i;
  }
  EXPECT_LT(d[d_lo], 0.85 * uniform);  // the effect this test explains is there
  EXPECT_GT(d[d_hi], 1.15 * uniform);
  EXPECT_GT(far_lo, exact * 0.97);
  EXPECT_LT(far_hi, exact * 1.03);
}

// Two 40 x 40 plates 1 apart facing each other, albedo 0.5, the one at z = 0 emitting Le = 1;
// with `strips` > 0 the receiver is cut into 2 * strips slivers of aspect 1 : strips.
Scene Plates(int strips) {
  Scene s;
  const uint32_t e = AddMaterial(&s, "emitter", vec3(0.5f), vec3(1.0f));
  const uint32_t r = AddMaterial(&s, "receiver", vec3(0.5f), vec3(0.0f));
  AddQuadFacing(&s, {-20, -20, 0}, {20, -20, 0}, {20, 20, 0}, {-20, 20, 0}, {0, 0, 1}, e);
  if (strips == 0) {
    AddQuadFacing(&s, {-20, -20, 1}, {20, -20, 1}, {20, 20, 1}, {-20, 20, 1}, {0, 0, 0}, r);
  }
  for (int i = 0; i < strips; ++i) {
    const float x0 = -20 + 40.0f * i / strips, x1 = -20 + 40.0f * (i + 1) / strips;
    // Two slivers per strip, both facing -z (towards the emitter).
    AddTriangle(&s, {x0, -20, 1}, {x0, 20, 1}, {x1, 20, 1}, r);
    AddTriangle(&s, {x0, -20, 1}, {x1, 20, 1}, {x1, -20, 1}, r);
  }
  Finish(&s);
  return s;
}

TEST(Plates, LargeParallelPlatesMatchTheInfiniteCase) {
  RAD_REQUIRE_GL();
  // L1 = (Le1 + rho1 Le2)/(1 - rho1 rho2) = 1.333333, L2 = 0.666667 at the centre of two
  // 40 x 40 plates 1 apart (the centre sees 99.75% of the other plate).
  Scene s = Plates(0);
  Baked k = Bake(s, Settings(1.0, 32, 40, 1e-5));
  ExpectAllFinite(k.result);
  const double probe_r = 0.01 * s.bounds.Diagonal();
  const ProbeResult p1 =
      EvaluateProbe(s, k.atlas, k.result.lightmap, {dvec3(0.5, 0.5, 0), dvec3(0, 0, 1)}, probe_r);
  const ProbeResult p2 =
      EvaluateProbe(s, k.atlas, k.result.lightmap, {dvec3(0.5, 0.5, 1), dvec3(0, 0, -1)}, probe_r);
  ASSERT_TRUE(p1.error.empty() && p2.error.empty());
  EXPECT_NEAR(p1.radiance.r, 4.0 / 3.0, 0.01 * 4.0 / 3.0);
  EXPECT_NEAR(p2.radiance.r, 2.0 / 3.0, 0.01 * 2.0 / 3.0);
  EXPECT_LT(p1.radiance.r, 4.0 / 3.0);  // finite plates lose light at their edges
  EXPECT_LT(p2.radiance.r, 2.0 / 3.0);
}

Scene Cornell(float scale = 1, float light_scale = 1) {
  auto s = LoadScene(std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.obj");
  EXPECT_TRUE(s.ok()) << s.status();
  for (vec3& p : s->positions) p *= scale;
  for (Material& m : s->materials) m.ke *= light_scale;
  Finish(&*s);
  return *std::move(s);
}

struct CornellCheck {
  dvec3 position, normal;
  double form_factor;  // docs/references.md
  vec3 albedo;
};
const CornellCheck kCornellDirect[] = {
    {{278, 450, 559.2}, {0, 0, -1}, 0.0157380, {0.725f, 0.71f, 0.68f}},
    {{0, 450, 279.5}, {1, 0, 0}, 0.0165890, {0.14f, 0.45f, 0.091f}},
    {{500, 0, 100}, {0, 1, 0}, 0.0089010, {0.725f, 0.71f, 0.68f}},
};
const vec3 kLight(17, 12, 4);

void CheckCornellDirect(float scale, float light_scale, double tol) {
  Scene s = Cornell(scale, light_scale);
  Baked k = Bake(s, Settings(15.0 * scale, 64, 1, 0));
  ExpectAllFinite(k.result);
  for (const CornellCheck& c : kCornellDirect) {
    const ProbeResult p =
        EvaluateProbe(s, k.atlas, k.result.lightmap, {c.position * double(scale), c.normal},
                      0.01 * s.bounds.Diagonal());
    ASSERT_TRUE(p.error.empty()) << p.error;
    for (int ch = 0; ch < 3; ++ch) {
      const double exact = c.albedo[ch] * kLight[ch] * light_scale * c.form_factor;
      EXPECT_NEAR(p.radiance[ch], exact, tol * exact)
          << "probe " << c.position.x << "," << c.position.y << "," << c.position.z << " channel "
          << ch << " scale " << scale << " light x" << light_scale;
    }
  }
}

TEST(Cornell, DirectLightMatchesTheCheckValues) {
  RAD_REQUIRE_GL();
  CheckCornellDirect(1, 1, 0.01);
}

TEST(Cornell, SameRelativeAccuracyAtAnyScaleAndBrightness) {
  RAD_REQUIRE_GL();
  CheckCornellDirect(1e-3f, 1, 0.01);
  CheckCornellDirect(1e4f, 1, 0.01);
  CheckCornellDirect(1, 1e6f / 17, 0.01);
}

TEST(Cornell, LightGapDoesNotLeakAndIncrementsFall) {
  RAD_REQUIRE_GL();
  Scene s = Cornell();
  BakeSettings b = Settings(15.0, 32, 4, 0);
  b.extrapolate = false;
  Baked k = Bake(s, b);
  ExpectAllFinite(k.result);
  // Plain Jacobi: each pass's increment (the newest bounce) is smaller than the last.
  for (size_t i = 1; i < k.result.passes.size(); ++i) {
    const double inc = k.result.passes[i].residual, prev = k.result.passes[i - 1].residual;
    EXPECT_LT(inc, prev) << "pass " << i + 1;
  }
  // The ceiling around the light (0.1 mm above it) sees no direct light; its texels next to
  // the light's edge must match those a little farther away (no leak, no dark seam).
  const double r = 0.01 * s.bounds.Diagonal();
  auto ceiling = [&](double x, double z) {
    const ProbeResult p =
        EvaluateProbe(s, k.atlas, k.result.lightmap, {dvec3(x, 548.8, z), dvec3(0, -1, 0)}, r);
    EXPECT_TRUE(p.error.empty());
    return p.radiance;
  };
  // Light spans x 213..343, z 227..332.
  const vec3 near_edge = ceiling(343 + 8, 280), farther = ceiling(343 + 40, 280);
  const vec3 above_light = ceiling(278, 280);
  for (int c = 0; c < 3; ++c) {
    EXPECT_GT(near_edge[c], 0.0f);
    EXPECT_NEAR(near_edge[c], farther[c], 0.15 * farther[c]) << "channel " << c;
    EXPECT_LT(above_light[c], 2 * farther[c]) << "channel " << c;
  }
  // Pass 1 is direct light only: the ceiling is behind the light's emitting side.
  Baked one = Bake(s, Settings(15.0, 32, 1, 0));
  for (size_t i = 0; i < one.atlas.texels.size(); ++i) {
    const Texel& t = one.atlas.texels[i];
    if (std::fabs(t.position.y - 548.8f) < 1e-3f && t.normal.y < -0.9f) {
      ASSERT_EQ(one.result.h[i].r, 0.0f)
          << "ceiling texel at " << t.position.x << "," << t.position.z;
    }
  }
}

TEST(Stability, SliverAndDegenerateTrianglesKeepAccuracy) {
  RAD_REQUIRE_GL();
  // The parallel plates with the receiver cut into slivers (aspect 1:400); values as for the
  // plain plates, nothing non-finite. (Zero-area triangles never get this far: the loader
  // drops them, core/scene_loader_test.cc.)
  Scene s = Plates(400);
  Baked k = Bake(s, Settings(1.0, 32, 40, 1e-5));
  ExpectAllFinite(k.result);
  const ProbeResult p2 =
      EvaluateProbe(s, k.atlas, k.result.lightmap, {dvec3(0.5, 0.5, 1), dvec3(0, 0, -1)}, 1.0);
  ASSERT_TRUE(p2.error.empty());
  EXPECT_NEAR(p2.radiance.r, 2.0 / 3.0, 0.01 * 2.0 / 3.0);
  for (size_t i = 0; i < k.atlas.texels.size(); ++i) ASSERT_TRUE(IsFinite(k.result.h[i]));
}

TEST(Properties, ShardingGivesBitIdenticalLightmaps) {
  RAD_REQUIRE_GL();
  Scene s = Cornell();
  BakeSettings b = Settings(20.0, 32, 3, 0, 0.02);
  Baked one = Bake(s, b, {}, 1);
  GlGathererOptions small_batches;
  small_batches.batch_size = 7;
  Baked many = Bake(s, b, small_batches, 5);
  ASSERT_EQ(one.result.lightmap.texels.size(), many.result.lightmap.texels.size());
  EXPECT_EQ(std::memcmp(one.result.lightmap.texels.data(), many.result.lightmap.texels.data(),
                        one.result.lightmap.texels.size() * sizeof(vec3)),
            0);
  std::printf("sharding: renderer=%s texels=%zu identical\n", one.renderer.c_str(),
              one.atlas.texels.size());
}

TEST(Adaptive, InterpolationSavesHemicubesAndKeepsProbesWithinOnePercent) {
  RAD_REQUIRE_GL();
  Scene s = Cornell();
  Baked full = Bake(s, Settings(10.0, 32, 3, 0, 0));
  Baked adaptive = Bake(s, Settings(10.0, 32, 3, 0, 0.02));
  EXPECT_LT(adaptive.result.total_gathered, full.result.total_gathered * 0.8);
  EXPECT_GT(adaptive.result.total_interpolated, 0);
  const dvec3 probes[][2] = {{{278, 450, 559.2}, {0, 0, -1}}, {{0, 450, 279.5}, {1, 0, 0}},
                             {{500, 0, 100}, {0, 1, 0}},      {{278, 548.8, 100}, {0, -1, 0}},
                             {{400, 300, 559.2}, {0, 0, -1}}, {{552, 200, 300}, {-1, 0, 0}}};
  for (const auto& p : probes) {
    const ProbeResult a =
        EvaluateProbe(s, adaptive.atlas, adaptive.result.lightmap, {p[0], p[1]}, 10);
    const ProbeResult f = EvaluateProbe(s, full.atlas, full.result.lightmap, {p[0], p[1]}, 10);
    ASSERT_TRUE(a.error.empty() && f.error.empty());
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(a.radiance[c], f.radiance[c], 0.01 * f.radiance[c])
          << p[0].x << "," << p[0].y << "," << p[0].z;
  }
  std::printf("adaptive: gathered %lld vs %lld, interpolated %lld\n",
              static_cast<long long>(adaptive.result.total_gathered),
              static_cast<long long>(full.result.total_gathered),
              static_cast<long long>(adaptive.result.total_interpolated));
}

TEST(Skips, NoEmittersMeansNoGather) {
  RAD_REQUIRE_GL();
  Scene s = FurnaceCube(1, 0.5f, 0);
  Baked k = Bake(s, Settings(0.25, 16, 10, 1e-3));
  EXPECT_EQ(k.result.stop_reason, "no_emitters");
  EXPECT_EQ(k.result.total_gathered, 0);
  for (const vec3& v : k.result.lightmap.texels) EXPECT_EQ(v, vec3(0.0f));
}

TEST(Skips, UnreachableEmitterStopsAfterPassOne) {
  RAD_REQUIRE_GL();
  // An emitter facing away from a closed receiver box it sits outside of.
  Scene s = FurnaceCube(1, 0.5f, 0);
  const uint32_t e = AddMaterial(&s, "away", vec3(0.0f), vec3(5.0f));
  AddQuadFacing(&s, {3, 0, 0}, {4, 0, 0}, {4, 1, 0}, {3, 1, 0}, {3.5f, 0.5f, -5.0f}, e);
  Finish(&s);
  Baked k = Bake(s, Settings(0.25, 16, 10, 1e-3));
  EXPECT_EQ(k.result.stop_reason, "no_emitter_reachable");
  EXPECT_EQ(k.result.passes.size(), 1u);
}

}  // namespace
}  // namespace rad::testing
