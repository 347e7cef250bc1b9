// The tracer on scenes with closed-form answers (no GL: the lightmaps are constant pages
// built here, so the expected radiance follows from the formulas in docs/tracer.md).
#include "worker/trace/tracer.h"

#include <cstring>
#include <thread>

#include <gtest/gtest.h>

#include "core/trace/brdf.h"
#include "testing/test_scenes.h"

namespace rad {
namespace {

using testing::AddMaterial;
using testing::AddQuadFacing;
using testing::Finish;

// Gives every triangle lightmap UVs on one 4x4 page whose texels all hold `h`.
Lightmap ConstantLightmap(Scene* s, vec3 h) {
  s->uv1.assign(s->positions.size(), vec2(0.5f));
  s->lightmap_page.assign(s->TriangleCount(), 0);
  Lightmap lm;
  lm.width = lm.height = 4;
  lm.pages = 1;
  lm.texels.assign(16, h);
  return lm;
}

JobSettings Settings(vec3 eye, vec3 at, vec3 up, double fov, int w, int h, int spp) {
  JobSettings s;
  s.camera.position = dvec3(eye);
  s.camera.look_at = dvec3(at);
  s.camera.up = dvec3(up);
  s.camera.vertical_fov_deg = fov;
  s.image = ImageSettings{w, h, spp};
  return s;
}

std::vector<vec3> RenderAll(const Tracer& t, TraceStats* stats, int threads = 1) {
  RenderedImage r = RenderTiles(t, t.Tiles(), threads);
  if (stats) stats->Add(r.stats);
  return r.rgb;
}

// A mirror floor (z = 0, facing +z) under a large emitting ceiling (facing down), camera
// looking at the floor at 60 degrees from its normal through a narrow field of view: every
// pixel sees Schlick(F0, cos) * Le + (1 - metallic) * base * (1 - F) * H.
Scene MirrorScene(float metallic, vec3 base, vec3 le) {
  Scene s;
  const uint32_t floor = AddMaterial(&s, "mirror", base, vec3(0.0f));
  s.materials[floor].metallic = metallic;
  s.materials[floor].roughness = 0.0f;
  s.materials[floor].ks = vec3(0.04f);
  const uint32_t light = AddMaterial(&s, "light", vec3(0.0f), le);
  const float r = 1000;
  AddQuadFacing(&s, {-r, -r, 0}, {r, -r, 0}, {r, r, 0}, {-r, r, 0}, {0, 0, 1}, floor);
  AddQuadFacing(&s, {-r, -r, 10}, {r, -r, 10}, {r, r, 10}, {-r, r, 10}, {0, 0, 0}, light);
  Finish(&s);
  return s;
}

TEST(Tracer, AnalyticMirror) {
  for (float metallic : {0.0f, 1.0f}) {
    const vec3 base(0.8f, 0.5f, 0.2f), le(3.0f, 2.0f, 1.0f), h(0.7f);
    Scene s = MirrorScene(metallic, base, le);
    Lightmap lm = ConstantLightmap(&s, h);
    // Eye at height 5, looking at the origin 60 degrees off the normal.
    const float a = static_cast<float>(60 * kPi / 180);
    const vec3 eye(0.0f, -5 * std::tan(a), 5.0f);
    auto t =
        Tracer::Create(std::move(s), std::move(lm),
                       Settings(eye, vec3(0.0f), vec3(0, 0, 1), 0.05, 8, 8, 4), OctreeOptions{});
    ASSERT_TRUE(t.ok()) << t.status();
    TraceStats stats;
    const auto img = RenderAll(**t, &stats);
    const vec3 f0 = glm::mix(vec3(0.04f), base, metallic);
    const vec3 f = f0 + (vec3(1.0f) - f0) * std::pow(1.0f - 0.5f, 5.0f);
    const vec3 want = f * le + (1 - metallic) * base * (vec3(1.0f) - f) * h;
    for (const vec3& px : img)
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(px[c], want[c], 2e-3 * want[c]) << "metallic " << metallic;
    EXPECT_EQ(stats.mirror_bounces, stats.samples);
    EXPECT_EQ(stats.glossy_branches, 0);
    EXPECT_EQ(stats.non_finite_samples, 0);
  }
}

// A rough white metal floor (F0 = 1) inside a closed emitting box (Le = 1, every face
// facing in): each reflected ray hits an emitter, so the pixel is the directional albedo
// of the GGX lobe with F = 1 (docs/references.md: alpha 0.5 -> 0.6879 at normal incidence).
// Area-sampled highlights and glossy rays together must count the light exactly once (MIS).
Scene GlossyFurnace(float roughness, float metallic) {
  Scene s;
  const uint32_t floor = AddMaterial(&s, "floor", vec3(1.0f), vec3(0.0f));
  s.materials[floor].metallic = metallic;
  s.materials[floor].roughness = roughness;
  s.materials[floor].ks = vec3(0.04f);
  const uint32_t light = AddMaterial(&s, "light", vec3(0.0f), vec3(1.0f));
  const float r = 100, top = 50;
  const vec3 c(0, 0, 1);
  AddQuadFacing(&s, {-r, -r, 0}, {r, -r, 0}, {r, r, 0}, {-r, r, 0}, c, floor);
  AddQuadFacing(&s, {-r, -r, top}, {r, -r, top}, {r, r, top}, {-r, r, top}, c, light);
  AddQuadFacing(&s, {-r, -r, -1}, {r, -r, -1}, {r, -r, top}, {-r, -r, top}, c, light);
  AddQuadFacing(&s, {-r, r, -1}, {r, r, -1}, {r, r, top}, {-r, r, top}, c, light);
  AddQuadFacing(&s, {-r, -r, -1}, {-r, r, -1}, {-r, r, top}, {-r, -r, top}, c, light);
  AddQuadFacing(&s, {r, -r, -1}, {r, r, -1}, {r, r, top}, {r, -r, top}, c, light);
  Finish(&s);
  return s;
}

double MeanLuminance(const std::vector<vec3>& img) {
  double sum = 0;
  for (const vec3& p : img) sum += p.x;
  return sum / static_cast<double>(img.size());
}

TEST(Tracer, GlossyMetalFurnaceMatchesDirectionalAlbedo) {
  for (const auto& [roughness, want] : {std::pair{std::sqrt(0.5f), 0.6879}, {1.0f, 0.306853}}) {
    Scene s = GlossyFurnace(roughness, 1.0f);
    Lightmap lm = ConstantLightmap(&s, vec3(1.0f));
    auto t =
        Tracer::Create(std::move(s), std::move(lm),
                       Settings({0, 0, 20}, {0, 0, 0}, {0, 1, 0}, 0.5, 8, 8, 16), OctreeOptions{});
    ASSERT_TRUE(t.ok()) << t.status();
    TraceStats stats;
    const double v = MeanLuminance(RenderAll(**t, &stats));
    EXPECT_NEAR(v, want, 0.01 * want) << "roughness " << roughness;
    EXPECT_GT(stats.shadow_rays, 0);
    EXPECT_EQ(stats.glossy_branches, stats.samples);
    EXPECT_EQ(stats.non_finite_samples, 0);
  }
}

TEST(Tracer, WhiteFurnaceNeverAboveOne) {
  // White dielectric (base 1, F0 0.04) lit by H = 1 and a surrounding emitter Le = 1: the
  // layered material returns at most what it receives.
  for (float roughness : {0.0f, 0.3f, 0.7f, 1.0f}) {
    Scene s = GlossyFurnace(roughness, 0.0f);
    Lightmap lm = ConstantLightmap(&s, vec3(1.0f));
    for (const vec3 eye : {vec3(0, 0, 20), vec3(0, -40, 5)}) {
      Scene copy = s;
      Lightmap lmc = lm;
      const vec3 up = eye.y == 0 ? vec3(0, 1, 0) : vec3(0, 0, 1);
      auto t = Tracer::Create(std::move(copy), std::move(lmc),
                              Settings(eye, {0, 0, 0}, up, 1.0, 8, 8, 16), OctreeOptions{});
      ASSERT_TRUE(t.ok()) << t.status();
      const double v = MeanLuminance(RenderAll(**t, nullptr));
      EXPECT_LE(v, 1.0 + 0.01) << "roughness " << roughness;
      EXPECT_GE(v, 0.95) << "roughness " << roughness;
    }
  }
}

Scene ShinyRoom() {
  Scene s = GlossyFurnace(0.4f, 0.5f);
  // Make most walls diffuse and the ceiling a small light, so pixels differ.
  s.materials.push_back(Material{"wall", vec3(0.6f, 0.3f, 0.2f), vec3(0.0f)});
  for (size_t t = 2; t < s.TriangleCount(); ++t) s.material[t] = 2;
  s.material[2] = s.material[3] = 1;
  return s;
}

TEST(Tracer, ImageIndependentOfTileSizeThreadsAndOrder) {
  auto make = [](int tile_size) {
    Scene s = ShinyRoom();
    Lightmap lm = ConstantLightmap(&s, vec3(0.3f));
    JobSettings js = Settings({0, -60, 20}, {0, 0, 5}, {0, 0, 1}, 60.0, 37, 29, 4);
    js.trace.tile_size = tile_size;
    js.seed = 7;
    return *Tracer::Create(std::move(s), std::move(lm), js, OctreeOptions{});
  };
  const auto a = make(32);
  const auto img_a = RenderAll(*a, nullptr, 1);
  const auto b = make(7);
  const auto img_b = RenderAll(*b, nullptr, 2);
  ASSERT_EQ(img_a.size(), img_b.size());
  EXPECT_EQ(std::memcmp(img_a.data(), img_b.data(), img_a.size() * sizeof(vec3)), 0);
  // Reverse tile order, one thread.
  const auto c = make(5);
  auto tiles = c->Tiles();
  std::vector<vec3> img_c(img_a.size());
  for (auto it = tiles.rbegin(); it != tiles.rend(); ++it) {
    const TileResult r = c->RenderTile(*it);
    for (int y = 0; y < r.rect.height; ++y)
      for (int x = 0; x < r.rect.width; ++x)
        img_c[static_cast<size_t>(r.rect.y0 + y) * 37 + r.rect.x0 + x] =
            r.rgb[y * r.rect.width + x];
  }
  EXPECT_EQ(std::memcmp(img_a.data(), img_c.data(), img_a.size() * sizeof(vec3)), 0);
  // A different seed changes the noise (the test could fail).
  Scene s = ShinyRoom();
  Lightmap lm = ConstantLightmap(&s, vec3(0.3f));
  JobSettings js = Settings({0, -60, 20}, {0, 0, 5}, {0, 0, 1}, 60.0, 37, 29, 4);
  js.seed = 8;
  const auto d = *Tracer::Create(std::move(s), std::move(lm), js, OctreeOptions{});
  const auto img_d = RenderAll(*d, nullptr, 2);
  EXPECT_NE(std::memcmp(img_a.data(), img_d.data(), img_a.size() * sizeof(vec3)), 0);
}

TEST(Tracer, SkipsAndConventions) {
  // Camera looking away from everything: every tile takes the background fast path.
  Scene s = MirrorScene(1.0f, vec3(0.5f), vec3(1.0f));
  Lightmap lm = ConstantLightmap(&s, vec3(0.0f));
  JobSettings js = Settings({0, 0, 2000}, {0, 0, 3000}, {0, 1, 0}, 30.0, 64, 64, 4);
  js.trace.tile_size = 16;
  auto t = Tracer::Create(std::move(s), std::move(lm), js, OctreeOptions{});
  ASSERT_TRUE(t.ok());
  TraceStats stats;
  RenderAll(**t, &stats);
  EXPECT_EQ(stats.background_tiles, 16);
  EXPECT_EQ(stats.background_samples, 64 * 64 * 4);
  EXPECT_EQ(stats.reflection_rays, 0);

  // Image convention: top row first, camera right = image right. A red quad on the right
  // of the view and a green one at the top.
  Scene c;
  const uint32_t red = AddMaterial(&c, "red", vec3(0.0f), vec3(1, 0, 0));
  const uint32_t green = AddMaterial(&c, "green", vec3(0.0f), vec3(0, 1, 0));
  // Camera at the origin looking +z with up +y: its right is -x (right = forward x up).
  AddQuadFacing(&c, {-3, -1, 10}, {-1, -1, 10}, {-1, 1, 10}, {-3, 1, 10}, {0, 0, 0}, red);
  AddQuadFacing(&c, {-1, 1.5f, 10}, {1, 1.5f, 10}, {1, 3, 10}, {-1, 3, 10}, {0, 0, 0}, green);
  // And one facing away (back face: black, counted).
  AddQuadFacing(&c, {1, -1, 10}, {3, -1, 10}, {3, 1, 10}, {1, 1, 10}, {0, 0, 20}, red);
  Finish(&c);
  Lightmap clm = ConstantLightmap(&c, vec3(0.0f));
  auto ct =
      Tracer::Create(std::move(c), std::move(clm),
                     Settings({0, 0, 0}, {0, 0, 10}, {0, 1, 0}, 40.0, 40, 40, 1), OctreeOptions{});
  ASSERT_TRUE(ct.ok());
  TraceStats cs;
  const auto img = RenderAll(**ct, &cs);
  auto px = [&](int x, int y) { return img[static_cast<size_t>(y) * 40 + x]; };
  EXPECT_EQ(px(34, 20), vec3(1, 0, 0));  // right half: the quad at -x
  EXPECT_EQ(px(20, 3), vec3(0, 1, 0));   // top rows: the quad at +y
  EXPECT_EQ(px(5, 20), vec3(0.0f));      // left: the back face is black
  EXPECT_GT(cs.back_face_hits, 0);
  EXPECT_GT(cs.emitter_hits, 0);
}

TEST(Tracer, RejectsSceneWithoutLightmap) {
  Scene s = MirrorScene(1.0f, vec3(0.5f), vec3(1.0f));
  auto t = Tracer::Create(std::move(s), Lightmap{}, JobSettings{}, OctreeOptions{});
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("not a baked scene"), std::string::npos) << t.status();
}

}  // namespace
}  // namespace rad
