#include "core/bake/lightmap.h"

#include <filesystem>
#include <random>

#include <gtest/gtest.h>

#include "core/scene/scene_loader.h"

namespace rad {
namespace {

struct Fixture {
  Scene scene;
  Atlas atlas;
};

Fixture Cornell(double texel) {
  Fixture f;
  auto s = LoadScene(std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.obj");
  EXPECT_TRUE(s.ok());
  f.scene = *std::move(s);
  AtlasOptions o;
  o.texel_size = texel;
  auto a = BuildAtlas(f.scene, o);
  EXPECT_TRUE(a.ok());
  f.atlas = *std::move(a);
  return f;
}

// The seed's "fades to black" artefact: a bilinear lookup anywhere inside any triangle must
// read only filled texels. With every texel 1, every lookup must return exactly 1.
TEST(Lightmap, BilinearLookupsInsideTrianglesNeverReadUnlitTexels) {
  for (double texel : {7.0, 23.0}) {
    Fixture f = Cornell(texel);
    std::vector<vec3> ones(f.atlas.texels.size(), vec3(1.0f));
    std::vector<uint8_t> valid(f.atlas.texels.size(), 1);
    const Lightmap lm = BuildLightmap(f.atlas, ones, valid);
    std::mt19937 rng(1);
    std::uniform_real_distribution<float> u(0, 1);
    for (size_t t = 0; t < f.scene.TriangleCount(); ++t) {
      for (int k = 0; k < 2000; ++k) {
        float b1 = u(rng), b2 = u(rng);
        if (b1 + b2 > 1) {
          b1 = 1 - b1;
          b2 = 1 - b2;
        }
        if (k < 3) {  // the corners themselves
          b1 = k == 1;
          b2 = k == 2;
        }
        const vec2 uv = (1 - b1 - b2) * f.atlas.uv1[3 * t] + b1 * f.atlas.uv1[3 * t + 1] +
                        b2 * f.atlas.uv1[3 * t + 2];
        const vec3 v = lm.Sample(f.atlas.triangle_page[t], uv);
        ASSERT_NEAR(v.r, 1.0f, 1e-6f)
            << "triangle " << t << " b=" << b1 << "," << b2 << " texel " << texel;
      }
    }
  }
}

TEST(Lightmap, InvalidTexelsAreFilledFromValidNeighbours) {
  Fixture f = Cornell(20);
  std::vector<vec3> v(f.atlas.texels.size(), vec3(2.0f));
  std::vector<uint8_t> valid(f.atlas.texels.size(), 1);
  for (size_t i = 0; i < v.size(); i += 3) {
    valid[i] = 0;
    v[i] = vec3(1e9f);  // must not leak into the result
  }
  const Lightmap lm = BuildLightmap(f.atlas, v, valid);
  for (const Texel& t : f.atlas.texels) ASSERT_EQ(lm.At(t.page, t.x, t.y), vec3(2.0f));
}

TEST(Lightmap, ExrRoundTripIsExact) {
  Fixture f = Cornell(20);
  std::vector<vec3> v(f.atlas.texels.size());
  for (size_t i = 0; i < v.size(); ++i) v[i] = vec3(1000.0f + i, 1e-6f * i, 3.25f);
  const Lightmap lm = BuildLightmap(f.atlas, v, std::vector<uint8_t>(v.size(), 1));
  const std::string dir = (std::filesystem::path(::testing::TempDir()) / "rad_lm_test").string();
  auto files = WriteLightmapExr(lm, dir);
  ASSERT_TRUE(files.ok()) << files.status();
  std::vector<std::string> paths;
  for (const std::string& f2 : *files) paths.push_back(dir + "/" + f2);
  auto back = ReadLightmapExr(paths);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->texels.size(), lm.texels.size());
  for (size_t i = 0; i < lm.texels.size(); ++i) ASSERT_EQ(back->texels[i], lm.texels[i]);
}

}  // namespace
}  // namespace rad
