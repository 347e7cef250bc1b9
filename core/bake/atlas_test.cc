#include "core/bake/atlas.h"

#include <random>

#include <gtest/gtest.h>

#include "core/scene/scene_loader.h"

namespace rad {
namespace {

Scene Cornell() {
  auto s = LoadScene(std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.obj");
  EXPECT_TRUE(s.ok()) << s.status();
  return *std::move(s);
}

TEST(ClipSquareTriangle, KnownAreasAndCentroids) {
  using glm::dvec2;
  dvec2 c;
  // Triangle covering the lower-left half of the unit square.
  EXPECT_NEAR(ClipSquareTriangle(0, 0, {0, 0}, {1, 0}, {0, 1}, &c), 0.5, 1e-12);
  EXPECT_NEAR(c.x, 1.0 / 3, 1e-12);
  EXPECT_NEAR(c.y, 1.0 / 3, 1e-12);
  // A big triangle containing the square, either winding.
  EXPECT_NEAR(ClipSquareTriangle(3, 4, {-10, -10}, {30, -10}, {-10, 30}, &c), 1.0, 1e-12);
  EXPECT_NEAR(ClipSquareTriangle(3, 4, {-10, -10}, {-10, 30}, {30, -10}, &c), 1.0, 1e-12);
  EXPECT_NEAR(c.x, 3.5, 1e-12);
  // Disjoint.
  EXPECT_EQ(ClipSquareTriangle(5, 5, {0, 0}, {1, 0}, {0, 1}, &c), 0.0);
}

TEST(Atlas, CornellChartsCoverEveryTexelOnceAndSampleInsideTriangles) {
  const Scene s = Cornell();
  AtlasOptions o;
  o.texel_size = 10;
  auto a = BuildAtlas(s, o);
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->charts.size(),
            16u);  // 16 planar quads (the red wall's two halves are within 10 deg)
  EXPECT_EQ(a->page_count, 1);
  // Each page texel maps to at most one texel record and back.
  std::vector<int> seen(a->texels.size(), 0);
  for (uint32_t p = 0; p < static_cast<uint32_t>(a->page_count); ++p)
    for (int y = 0; y < a->page_height; ++y)
      for (int x = 0; x < a->page_width; ++x) {
        const int32_t i = a->TexelAt(p, x, y);
        if (i < 0) continue;
        ++seen[i];
        EXPECT_EQ(a->texels[i].x, static_cast<uint32_t>(x));
        EXPECT_EQ(a->texels[i].y, static_cast<uint32_t>(y));
      }
  for (int v : seen) ASSERT_EQ(v, 1);
  // Coverage adds up to the surface area (planar charts: no projection loss here).
  double area = 0, covered = 0;
  for (size_t t = 0; t < s.TriangleCount(); ++t) area += s.Area(t);
  for (const Texel& t : a->texels) covered += t.coverage;
  EXPECT_NEAR(covered * o.texel_size * o.texel_size, area, 0.002 * area);
  // Sample points lie on (inside) their triangles.
  for (const Texel& t : a->texels) {
    ASSERT_GE(t.b1, 0.0f);
    ASSERT_GE(t.b2, 0.0f);
    ASSERT_LE(t.b1 + t.b2, 1.0f + 1e-6f);
    const vec3 p0 = s.positions[3 * t.triangle], p1 = s.positions[3 * t.triangle + 1],
               p2 = s.positions[3 * t.triangle + 2];
    const vec3 q = p0 + t.b1 * (p1 - p0) + t.b2 * (p2 - p0);
    ASSERT_LT(glm::length(q - t.position), 1e-3f);
    ASSERT_GT(t.coverage, 0.0f);
  }
}

TEST(Atlas, ChartsNeverOverlapAndRespectThePageLimit) {
  const Scene s = Cornell();
  AtlasOptions o;
  o.texel_size = 4;
  o.max_page_size = 256;
  auto a = BuildAtlas(s, o);
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_GT(a->page_count, 1);
  EXPECT_LE(a->page_width, 256);
  EXPECT_LE(a->page_height, 256);
  for (size_t i = 0; i < a->charts.size(); ++i)
    for (size_t j = i + 1; j < a->charts.size(); ++j) {
      const Chart &p = a->charts[i], &q = a->charts[j];
      if (p.page != q.page) continue;
      const bool disjoint = p.x0 + p.width <= q.x0 || q.x0 + q.width <= p.x0 ||
                            p.y0 + p.height <= q.y0 || q.y0 + q.height <= p.y0;
      ASSERT_TRUE(disjoint) << i << " " << j;
    }
  EXPECT_EQ(a->overlapping_texels, 0);
}

TEST(Atlas, LimitsAreClearErrors) {
  const Scene s = Cornell();
  AtlasOptions o;
  o.texel_size = 0.1;  // the floor alone would need 5528 texels per edge
  o.max_page_size = 2048;
  auto a = BuildAtlas(s, o);
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.status().message().find("bake.texel_size"), std::string::npos) << a.status();
  o.texel_size = 1;
  o.max_texels = 1000;
  a = BuildAtlas(s, o);
  ASSERT_FALSE(a.ok());
  EXPECT_EQ(a.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(a.status().message().find("bake.texel_size"), std::string::npos) << a.status();
}

TEST(Atlas, GivenLightmapUvsAreKept) {
  Scene s = Cornell();
  // Each triangle gets its own cell of a 8x8 grid as its lightmap UVs.
  s.uv1.resize(s.positions.size());
  for (size_t t = 0; t < s.TriangleCount(); ++t) {
    const float cx = (t % 8) / 8.0f, cy = (t / 8) / 8.0f;
    s.uv1[3 * t] = {cx + 0.01f, cy + 0.01f};
    s.uv1[3 * t + 1] = {cx + 0.11f, cy + 0.01f};
    s.uv1[3 * t + 2] = {cx + 0.01f, cy + 0.11f};
  }
  AtlasOptions o;
  o.texel_size = 10;
  auto a = BuildAtlas(s, o);
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->page_count, 1);
  for (size_t i = 0; i < s.uv1.size(); ++i) {
    EXPECT_NEAR(a->uv1[i].x, s.uv1[i].x, 1e-6f);
    EXPECT_NEAR(a->uv1[i].y, s.uv1[i].y, 1e-6f);
  }
  EXPECT_GT(a->texels.size(), 0u);
}

}  // namespace
}  // namespace rad
