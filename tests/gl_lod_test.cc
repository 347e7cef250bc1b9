// The gather's level of detail (core/bake/gather_lod.h) on a textured scene of the kind it is
// for: the Cornell box with a tessellated, textured sphere (testing/scale_scene.h), loaded
// from OBJ like a user's file. Baked with the full geometry (bake.lod_pixels 0) and with the
// default level of detail: the lightmaps agree within 0.5% (relative L1 over texels; measured
// 0.12%: 0.046% when borders were locked and nodes simplified their children's meshes), while the
// hemicubes draw fewer triangles.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/bake/bake_pipeline.h"
#include "testing/gl_fixture.h"
#include "testing/scale_scene.h"

namespace rad::testing {
namespace {

TEST(GlLod, SimplifiedFarGeometryChangesTheLightmapByLessThanHalfAPercent) {
  RAD_REQUIRE_GL();
  const std::string dir = ::testing::TempDir() + "/gl_lod_test";
  auto path = WriteScaleScene(dir, std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box", 12000);
  ASSERT_TRUE(path.ok()) << path.status();
  radiosity::v1::JobSpec spec;
  spec.mutable_bake()->set_texel_size(40);
  spec.mutable_bake()->set_hemicube_resolution(32);
  auto prepared = LoadBakeInputs(*path, spec, SceneLimits{});
  ASSERT_TRUE(prepared.ok()) << prepared.status();
  ASSERT_GT(prepared->scene.TriangleCount(), 11000u);
  ASSERT_EQ(prepared->settings.bake.lod_pixels, 0.5);  // the default
  BakeSettings bs = prepared->settings.bake;
  bs.max_passes = 4;
  bs.tolerance = 0;
  BakeSettings full = bs;
  full.lod_pixels = 0;
  const Baked a = Bake(prepared->scene, full), b = Bake(prepared->scene, bs);
  ASSERT_EQ(a.result.h.size(), b.result.h.size());
  double diff = 0, sum = 0;
  for (size_t i = 0; i < a.result.h.size(); ++i) {
    if (!a.result.valid[i] || !b.result.valid[i]) continue;
    for (int k = 0; k < 3; ++k) {
      diff += std::fabs(static_cast<double>(b.result.h[i][k]) - a.result.h[i][k]);
      sum += a.result.h[i][k];
    }
  }
  ASSERT_GT(sum, 0);
  // Triangles a face selects (drawn, hidden, or covering no pixel centre: the pixel test
  // drops sub-pixel triangles at any level of detail, docs/baker.md "Pixel test").
  auto selected = [](const GlGathererStats& st) {
    return static_cast<double>(st.triangles_drawn + st.triangles_hidden + st.triangles_no_pixel) /
           (5.0 * static_cast<double>(st.hemicubes));
  };
  std::printf(
      "lod vs full: relative L1 %.4f%%, triangles selected per face %.0f vs %.0f, drawn %.0f vs "
      "%.0f, coarse %lld\n",
      100 * diff / sum, selected(b.stats), selected(a.stats),
      b.stats.triangles_drawn / (5.0 * b.stats.hemicubes),
      a.stats.triangles_drawn / (5.0 * a.stats.hemicubes),
      static_cast<long long>(b.stats.chunks_coarse));
  EXPECT_LT(diff / sum, 0.005);
  EXPECT_EQ(a.stats.chunks_coarse, 0);
  EXPECT_EQ(a.stats.lod_triangles, 0);
  EXPECT_GT(b.stats.chunks_coarse, 0);
  // Fewer triangles selected per hemicube (most hemicubes here sit on the sphere, whose own
  // neighbourhood is drawn in full; docs/benchmarks.md "Scale").
  EXPECT_LT(selected(b.stats), 0.97 * selected(a.stats));
}

}  // namespace
}  // namespace rad::testing
