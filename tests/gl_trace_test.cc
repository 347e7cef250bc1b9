// Bake + trace against Cycles: the glossy Cornell box (metal floor, alpha 0.25; mirror tall
// block) rendered by rad-baker + rad-tracer's code paths, compared with
// bench/cycles/cornell_glossy_reference.exr (Blender 3.4.1 Cycles, 128x128, 65536 spp,
// rendered with the same light-path split: bench/cycles/render_cornell.py ... glossy).
#include <cstdio>
#include <filesystem>
#include <thread>

#include <gtest/gtest.h>

#include "core/scene/image_io.h"
#include "testing/gl_fixture.h"
#include "worker/bake/baker.h"
#include "worker/trace/local_trace.h"

namespace rad {
namespace {

TEST(GlossyCornell, MatchesCyclesReference) {
  RAD_REQUIRE_GL();
  const std::string dir = ::testing::TempDir() + "/glossy_cornell";
  std::filesystem::remove_all(dir);
  BakeJob job;
  job.scene_path = std::string(RAD_SOURCE_DIR) + "/scenes/cornell_glossy/cornell_glossy.obj";
  auto spec = ParseJobSpecJson(R"({
    "camera": {"position": [278, 273, -800], "look_at": [278, 273, 0], "up": [0, 1, 0],
               "vertical_fov_deg": 39.3077},
    "image": {"width": 128, "height": 128, "samples_per_pixel": 16},
    "bake": {"texel_size": 10, "hemicube_resolution": 32, "tolerance": 0.002}})",
                               "test");
  ASSERT_TRUE(spec.ok()) << spec.status();
  job.spec = *spec;
  job.out_dir = dir + "/bake";
  auto run = RunBake(job, testing::SharedGl());
  ASSERT_TRUE(run.ok()) << run.status();

  auto loaded = LoadBake(job.out_dir, "", 2);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const Tracer& t = *loaded->tracer;
  ASSERT_TRUE(t.has_specular());
  const int w = 128, h = 128;
  const RenderedImage rendered = RenderTiles(t, t.Tiles(), 2);
  const std::vector<vec3>& img = rendered.rgb;
  const TraceStats& stats = rendered.stats;
  EXPECT_EQ(stats.non_finite_samples, 0);
  EXPECT_GT(stats.glossy_branches, 0);
  EXPECT_GT(stats.mirror_bounces, 0);

  auto ref = ReadImage(std::string(RAD_SOURCE_DIR) + "/bench/cycles/cornell_glossy_reference.exr");
  ASSERT_TRUE(ref.ok()) << ref.status();
  ASSERT_EQ(ref->width, w);
  ASSERT_EQ(ref->height, h);
  // 8x8-pixel block means (both images carry per-pixel noise); relative L1 over blocks whose
  // reference is not black, in three regions: metal floor (bottom rows below the blocks),
  // the rest (walls, ceiling, blocks, mirror).
  const int b = 8, nb = w / b;
  double sum_all = 0, sum_floor = 0;
  int n_all = 0, n_floor = 0;
  std::string map;
  for (int by = 0; by < nb; ++by) {
    for (int bx = 0; bx < nb; ++bx) {
      dvec3 a(0.0), r(0.0);
      for (int y = 0; y < b; ++y)
        for (int x = 0; x < b; ++x) {
          a += dvec3(img[(by * b + y) * w + bx * b + x]);
          r += dvec3(ref->pixels[(by * b + y) * w + bx * b + x]);
        }
      a /= b * b;
      r /= b * b;
      const double lr = (r.x + r.y + r.z) / 3, la = (a.x + a.y + a.z) / 3;
      if (lr < 0.02) {
        map += "    .";
        continue;
      }
      const double e = std::fabs(la - lr) / lr;
      char cell[16];
      std::snprintf(cell, sizeof cell, "%5.1f", 100 * (la - lr) / lr);
      map += cell;
      sum_all += e;
      ++n_all;
      if (by >= 14) {
        sum_floor += e;
        ++n_floor;
      }
    }
    map += "\n";
  }
  std::printf("block errors (%%, ours vs Cycles):\n%s", map.c_str());
  const double l1_all = sum_all / n_all, l1_floor = sum_floor / n_floor;
  std::printf("relative L1 over blocks: all %.4f, metal floor rows %.4f\n", l1_all, l1_floor);
  // Measured 0.0087 / 0.0102 (llvmpipe, 10 mm texels, N = 32, 16 spp); the tolerance
  // leaves room for noise and lightmap resolution, not for a wrong light-path split (a
  // doubly counted highlight or a missing glossy bounce is several percent).
  EXPECT_LT(l1_all, 0.02);
  EXPECT_LT(l1_floor, 0.025);
}

}  // namespace
}  // namespace rad
