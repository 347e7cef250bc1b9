// Bake + trace against Cycles, each scene rendered by rad-baker + rad-tracer's code paths:
// - the glossy Cornell box (metal floor, alpha 0.25; mirror tall block) against
//   bench/cycles/cornell_glossy_reference.exr (Blender 3.4.1 Cycles, 128x128, 65536 spp,
//   rendered with the same light-path split: bench/cycles/render_cornell.py ... glossy);
// - the courtyard (scenes/courtyard: sun, point and spot lights, a sky, a checker texture, an
//   alpha-masked double-sided leaf screen, the file's camera) against
//   bench/cycles/courtyard_reference.exr (bench/cycles/render_courtyard.py).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/scene/image_io.h"
#include "core/util/file_util.h"
#include "testing/gl_fixture.h"
#include "worker/bake/baker.h"
#include "worker/trace/local_trace.h"

namespace rad {
namespace {

struct BlockErrors {
  double l1 = 0;    // mean over the blocks of |ours - reference| / reference (grey means)
  int blocks = 0;   // blocks compared
  std::string map;  // every block's signed error in percent ("." where left out)
};

// Compares 8 x 8-pixel block means of two w x h images (both carry per-pixel noise; the
// project's BlockRelativeErrors), leaving out blocks whose reference is black (mean under 0.02)
// or that `in(bx, by)` rejects.
BlockErrors CompareBlocks(const std::vector<vec3>& img, const std::vector<vec3>& ref, int w, int h,
                          const std::function<bool(int, int)>& in) {
  const int b = 8;
  const std::vector<double> e =
      BlockRelativeErrors(RgbImage{w, h, img}, RgbImage{w, h, ref}, b, 0.02);
  BlockErrors out;
  double sum = 0;
  for (int by = 0; by < h / b; ++by) {
    for (int bx = 0; bx < w / b; ++bx) {
      const double err = e[static_cast<size_t>(by) * (w / b) + bx];
      if (std::isnan(err) || (in && !in(bx, by))) {
        out.map += "    .";
        continue;
      }
      char cell[16];
      std::snprintf(cell, sizeof cell, "%5.1f", 100 * err);
      out.map += cell;
      sum += std::fabs(err);
      ++out.blocks;
    }
    out.map += "\n";
  }
  out.l1 = out.blocks > 0 ? sum / out.blocks : 0;
  return out;
}

// Bakes `scene` with rad-baker's pipeline into dir/bake, then renders the bake's view with the
// tracer on 2 threads (the tracer stage of `rad render`). An empty image after a failure.
struct BakedImage {
  bool has_specular = false;
  RenderedImage image;
};
BakedImage BakeAndRender(const std::string& scene, const radiosity::v1::JobSpec& spec,
                         const std::string& dir) {
  std::filesystem::remove_all(dir);
  BakeJob job;
  job.scene_path = scene;
  job.spec = spec;
  job.out_dir = dir + "/bake";
  BakedImage out;
  auto run = RunBake(job, testing::SharedGl());
  EXPECT_TRUE(run.ok()) << run.status();
  if (!run.ok()) return out;
  auto loaded = LoadBake(job.out_dir, "", 2);
  EXPECT_TRUE(loaded.ok()) << loaded.status();
  if (!loaded.ok()) return out;
  const Tracer& t = *loaded->tracer;
  out.has_specular = t.has_specular();
  out.image = RenderTiles(t, t.Tiles(), 2);
  return out;
}

TEST(GlossyCornell, MatchesCyclesReference) {
  RAD_REQUIRE_GL();
  auto spec = ParseJobSpecJson(R"({
    "camera": {"position": [278, 273, -800], "look_at": [278, 273, 0], "up": [0, 1, 0],
               "vertical_fov_deg": 39.3077},
    "image": {"width": 128, "height": 128, "samples_per_pixel": 16},
    "bake": {"texel_size": 10, "hemicube_resolution": 32, "tolerance": 0.002}})",
                               "test");
  ASSERT_TRUE(spec.ok()) << spec.status();
  const BakedImage baked =
      BakeAndRender(std::string(RAD_SOURCE_DIR) + "/scenes/cornell_glossy/cornell_glossy.obj",
                    *spec, ::testing::TempDir() + "/glossy_cornell");
  ASSERT_TRUE(baked.has_specular);
  const int w = 128, h = 128;
  const std::vector<vec3>& img = baked.image.rgb;
  ASSERT_EQ(img.size(), static_cast<size_t>(w * h));
  const TraceStats& stats = baked.image.stats;
  EXPECT_EQ(stats.non_finite_samples, 0);
  EXPECT_GT(stats.glossy_branches, 0);
  EXPECT_GT(stats.mirror_bounces, 0);

  auto ref = ReadImage(std::string(RAD_SOURCE_DIR) + "/bench/cycles/cornell_glossy_reference.exr");
  ASSERT_TRUE(ref.ok()) << ref.status();
  ASSERT_EQ(ref->width, w);
  ASSERT_EQ(ref->height, h);
  // 8x8-pixel block means (both images carry per-pixel noise); relative L1 over blocks whose
  // reference is not black, in two regions: the metal floor (block rows 14 and 15) and all.
  const BlockErrors all = CompareBlocks(img, ref->pixels, w, h, nullptr);
  const BlockErrors floor =
      CompareBlocks(img, ref->pixels, w, h, [](int, int by) { return by >= 14; });
  std::printf("block errors (%%, ours vs Cycles):\n%s", all.map.c_str());
  const double l1_all = all.l1, l1_floor = floor.l1;
  std::printf("relative L1 over blocks: all %.4f, metal floor rows %.4f\n", l1_all, l1_floor);
  // Measured 0.0087 / 0.0102 (llvmpipe, 10 mm texels, N = 32, 16 spp); the tolerance
  // leaves room for noise and lightmap resolution, not for a wrong light-path split (a
  // doubly counted highlight or a missing glossy bounce is several percent).
  EXPECT_LT(l1_all, 0.02);
  EXPECT_LT(l1_floor, 0.025);
}

// The lights real files use, in one glTF: Blender's importer reads the same file, and the
// reference script sets Cycles to the project's light model (docs/materials.md). No camera in
// the spec: the file's own. Image relative L1 (sum |ours - Cycles| / sum Cycles over pixels and
// channels) and over 8 x 8 block means.
TEST(Courtyard, MatchesCyclesReference) {
  RAD_REQUIRE_GL();
  const std::string src = std::string(RAD_SOURCE_DIR) + "/scenes/courtyard";
  auto spec_text = ReadFileBytes(src + "/spec.json");
  ASSERT_TRUE(spec_text.ok()) << spec_text.status();
  nlohmann::json spec_json = nlohmann::json::parse(*spec_text);  // the sky and the bake
  const int w = 160, h = 120;
  spec_json["image"] = {{"width", w}, {"height", h}, {"samples_per_pixel", 64}};
  auto spec = ParseJobSpecJson(spec_json.dump(), "spec.json");
  ASSERT_TRUE(spec.ok()) << spec.status();
  const BakedImage baked =
      BakeAndRender(src + "/scene.gltf", *spec, ::testing::TempDir() + "/courtyard");
  const std::vector<vec3>& img = baked.image.rgb;
  ASSERT_EQ(img.size(), static_cast<size_t>(w * h));
  EXPECT_EQ(baked.image.stats.non_finite_samples, 0);

  auto ref = ReadImage(std::string(RAD_SOURCE_DIR) + "/bench/cycles/courtyard_reference.exr");
  ASSERT_TRUE(ref.ok()) << ref.status();
  ASSERT_EQ(ref->width, w);
  ASSERT_EQ(ref->height, h);
  // Pixels that see only the sky (equal to its radiance in the reference) agree trivially:
  // left out of both measures.
  const vec3 sky(spec_json["environment"]["radiance"][0].get<float>(),
                 spec_json["environment"]["radiance"][1].get<float>(),
                 spec_json["environment"]["radiance"][2].get<float>());
  auto is_sky = [&](const vec3& c) {
    return glm::all(glm::lessThan(glm::abs(c - sky), vec3(1e-5f)));
  };
  double diff = 0, total = 0;
  for (int i = 0; i < w * h; ++i) {
    if (is_sky(ref->pixels[i])) continue;
    for (int c = 0; c < 3; ++c) {
      diff += std::fabs(double(img[i][c]) - double(ref->pixels[i][c]));
      total += ref->pixels[i][c];
    }
  }
  const BlockErrors blocks = CompareBlocks(img, ref->pixels, w, h, [&](int bx, int by) {
    for (int y = 0; y < 8; ++y)
      for (int x = 0; x < 8; ++x)
        if (is_sky(ref->pixels[(by * 8 + y) * w + bx * 8 + x])) return false;
    return true;
  });
  std::printf("block errors (%%, ours vs Cycles; . = some sky):\n%s", blocks.map.c_str());
  std::printf("relative L1 without the sky's pixels: image %.4f, %d blocks %.4f\n", diff / total,
              blocks.blocks, blocks.l1);
  // Measured 0.0143 / 0.0082 over 188 blocks (llvmpipe, 4 cm texels, N = 32, 64 spp); with
  // colours premultiplied by alpha (OpenImageIO's default, fixed) 0.0157 / 0.0115. Where the
  // error sits: the leaf screen's lit side reads 1-3% dark (its leaf pixels 2-5%, green most;
  // not explained yet), single blocks up to 7% where the lights' hard shadow edges cross them
  // (the lightmap reconstructs a shadow exact per texel, not per pixel), and both images' noise.
  EXPECT_LT(diff / total, 0.02);
  EXPECT_LT(blocks.l1, 0.02);
}

}  // namespace
}  // namespace rad
