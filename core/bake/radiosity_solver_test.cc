// The solver's pass logic against a closed form, with an analytic stand-in for the GPU: a
// "furnace" gatherer where every texel sees the area-mean outgoing radiance of the scene.
#include "core/bake/radiosity_solver.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/scene/scene_loader.h"

namespace rad {
namespace {

// Every point sees the (texel-mean) radiance Ke + Kd * H of the whole scene: the furnace when
// Ke and Kd are uniform. Deterministic and independent of batching.
class FurnaceGatherer : public Gatherer {
 public:
  FurnaceGatherer(const Atlas& atlas, float kd, float ke) : atlas_(atlas), kd_(kd), ke_(ke) {}
  absl::Status SetLightmap(const Lightmap& h) override {
    double sum = 0;
    for (const Texel& t : atlas_.texels) sum += h.At(t.page, t.x, t.y).r;
    mean_h_ = sum / atlas_.texels.size();
    return absl::OkStatus();
  }
  absl::Status Gather(const std::vector<GatherPoint>& points,
                      std::vector<GatherValue>* out) override {
    out->assign(points.size(), GatherValue{vec3(static_cast<float>(ke_ + kd_ * mean_h_)), 0.0f});
    calls_ += points.empty() ? 0 : 1;
    return absl::OkStatus();
  }
  std::string Renderer() const override { return "analytic furnace"; }
  int calls_ = 0;

 private:
  const Atlas& atlas_;
  double kd_, ke_, mean_h_ = 0;
};

struct Fixture {
  Scene scene;
  Atlas atlas;
};

Fixture Box(float kd, float ke) {
  Fixture f;
  auto s = LoadScene(std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.obj");
  EXPECT_TRUE(s.ok());
  f.scene = *std::move(s);
  for (Material& m : f.scene.materials) {
    m.kd = vec3(kd);
    m.ke = vec3(ke);
  }
  AtlasOptions o;
  o.texel_size = 40;
  f.atlas = *BuildAtlas(f.scene, o);
  return f;
}

TEST(Solver, ReachesTheClosedFormFromBelowInFewPasses) {
  for (float rho : {0.5f, 0.9f, 0.99f}) {
    Fixture f = Box(rho, 1);
    FurnaceGatherer g(f.atlas, rho, 1);
    BakeSettings b;
    b.max_passes = 100;
    b.tolerance = 1e-6;
    b.interpolation_threshold = 0;
    b.adaptive_step = 1;
    auto r = SolveRadiosity(f.scene, f.atlas, b, &g);
    ASSERT_TRUE(r.ok()) << r.status();
    const double exact = 1.0 / (1.0 - static_cast<double>(rho));
    for (const vec3& h : r->h) {
      // Here every texel rounds identically, the worst case for float32 lightmaps: the ratio's
      // rounding does not average out, and the result may overshoot by up to 2^-22/(1-rho)
      // (docs/accuracy.md; on the GPU the furnace stays below, tests/gl_bake_test.cc).
      const double bound = std::max(1e-6, std::ldexp(1.0, -22) / (1 - rho));
      EXPECT_LE(h.r, exact * (1 + bound)) << "rho " << rho;
      EXPECT_NEAR(h.r, exact, bound * exact) << "rho " << rho;
    }
    EXPECT_LT(r->passes.size(), 25u) << "rho " << rho;
    // The estimate never claims more accuracy than float lightmaps hold.
    EXPECT_GE(r->passes.back().estimated_error, std::ldexp(1.0, -23) / (1 - rho) * 0.999);
  }
}

TEST(Solver, PlainJacobiIncrementsFallByTheAlbedo) {
  Fixture f = Box(0.7f, 1);
  FurnaceGatherer g(f.atlas, 0.7f, 1);
  BakeSettings b;
  b.max_passes = 8;
  b.tolerance = 0;
  b.extrapolate = false;
  b.interpolation_threshold = 0;
  b.adaptive_step = 1;
  auto r = SolveRadiosity(f.scene, f.atlas, b, &g);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->passes.size(), 8u);
  EXPECT_EQ(r->stop_reason, "max_passes");
  for (const PassStats& p : r->passes) {
    const double hk = (1 - std::pow(0.7, p.pass)) / 0.3,
                 hk1 = (1 - std::pow(0.7, p.pass - 1)) / 0.3;
    EXPECT_NEAR(p.residual, (hk - hk1) / hk, 1e-5);
    // The bound-based estimate is never below the true remaining error.
    const double true_err = (1 / 0.3 - hk) / hk;
    EXPECT_GE(p.estimated_error, true_err * (1 - 1e-4)) << "pass " << p.pass;
    EXPECT_FALSE(p.extrapolated);
  }
}

TEST(Solver, AdaptiveSamplingInterpolatesAgreeingTexels) {
  Fixture f = Box(0.5f, 1);
  FurnaceGatherer g(f.atlas, 0.5f, 1);
  BakeSettings b;
  b.max_passes = 2;
  b.tolerance = 0;
  b.interpolation_threshold = 0.01;
  b.adaptive_step = 4;
  auto r = SolveRadiosity(f.scene, f.atlas, b, &g);
  ASSERT_TRUE(r.ok());
  // Uniform values everywhere: all but the coarse grid and chart borders are interpolated.
  EXPECT_GT(r->total_interpolated, r->total_gathered);
  EXPECT_EQ(r->total_interpolated + r->total_gathered,
            static_cast<int64_t>(2 * f.atlas.texels.size()));
  for (const vec3& h : r->h) EXPECT_NEAR(h.r, 1.5f, 1e-6f);
}

TEST(Solver, NoEmittersSkipsEverything) {
  Fixture f = Box(0.5f, 0);
  FurnaceGatherer g(f.atlas, 0.5f, 0);
  BakeSettings b;
  auto r = SolveRadiosity(f.scene, f.atlas, b, &g);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->stop_reason, "no_emitters");
  EXPECT_EQ(g.calls_, 0);
}

}  // namespace
}  // namespace rad
