// Hidden geometry for the gather (core/bake/gather_cull.h): which meshes are closed parts, and
// that the hidden test never drops a triangle some ray from the eye sees first (checked by
// brute-force ray casting in double precision, an oracle independent of the test's planes).
#include "core/bake/gather_cull.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "core/bake/gather_lod.h"
#include "testing/procedural.h"
#include "testing/test_scenes.h"

namespace rad {
namespace {

TEST(ClosedParts, WatertightOrientedMeshesAreParts) {
  Scene s;
  const uint32_t grey = testing::AddMaterial(&s, "grey", vec3(0.5f), vec3(0.0f));
  testing::AddTriangles(&s, Icosphere(2, 1.0f, vec3(0, 0, 0)), grey);        // outward
  testing::AddTriangles(&s, Icosphere(2, 1.0f, vec3(5, 0, 0)), grey, true);  // inward
  testing::AddQuad(&s, vec3(-3, -2, -3), vec3(-3, -2, 3), vec3(3, -2, 3), vec3(3, -2, -3), grey);
  std::vector<vec3> holed = Icosphere(2, 1.0f, vec3(10, 0, 0));
  holed.resize(holed.size() - 3);  // one triangle missing: open
  testing::AddTriangles(&s, holed, grey);
  testing::Finish(&s);
  const ClosedParts p = FindClosedParts(s);
  ASSERT_EQ(p.parts.size(), 2u);
  EXPECT_TRUE(p.parts[0].outward);
  EXPECT_FALSE(p.parts[1].outward);
  EXPECT_EQ(p.parts[0].triangles, 320);
  EXPECT_EQ(p.parts[1].triangles, 320);
  EXPECT_NEAR(p.parts[1].box.lo.x, 4.0f, 1e-5f);
  for (size_t t = 0; t < s.TriangleCount(); ++t)
    EXPECT_EQ(p.of_triangle[t], t < 320 ? 0 : t < 640 ? 1 : -1) << t;
}

TEST(ClosedParts, TwoSidedMaskedNonManifoldAndFlatAreNot) {
  auto parts_of = [](const Scene& s) { return FindClosedParts(s).parts.size(); };
  const std::vector<vec3> ball = Icosphere(1, 1.0f);
  {
    Scene s;
    const uint32_t m = testing::AddMaterial(&s, "two", vec3(0.5f), vec3(0.0f));
    s.materials[m].double_sided = true;
    testing::AddTriangles(&s, ball, m);
    EXPECT_EQ(parts_of(s), 0u);
  }
  {
    Scene s;
    const uint32_t m = testing::AddMaterial(&s, "leaf", vec3(0.5f), vec3(0.0f));
    s.materials[m].alpha_cutoff = 0.5f;
    testing::AddTriangles(&s, ball, m);
    EXPECT_EQ(parts_of(s), 0u);
  }
  {
    // Two tetrahedra sharing one edge: that edge has four uses.
    Scene s;
    const uint32_t m = testing::AddMaterial(&s, "grey", vec3(0.5f), vec3(0.0f));
    auto tetra = [&](vec3 a, vec3 b, vec3 c, vec3 d) {
      testing::AddTriangle(&s, a, c, b, m);
      testing::AddTriangle(&s, a, b, d, m);
      testing::AddTriangle(&s, b, c, d, m);
      testing::AddTriangle(&s, c, a, d, m);
    };
    tetra(vec3(0, 0, 0), vec3(1, 0, 0), vec3(0, 1, 0), vec3(0, 0, 1));
    EXPECT_EQ(parts_of(s), 1u);
    tetra(vec3(0, 0, 0), vec3(1, 0, 0), vec3(0, -1, 0), vec3(0, 0, -1));
    EXPECT_EQ(parts_of(s), 0u);
  }
  {
    // A quad and its reverse on top of it: every edge twice, opposite, but no volume.
    Scene s;
    const uint32_t m = testing::AddMaterial(&s, "grey", vec3(0.5f), vec3(0.0f));
    testing::AddQuad(&s, vec3(0, 0, 0), vec3(1, 0, 0), vec3(1, 1, 0), vec3(0, 1, 0), m);
    testing::AddQuad(&s, vec3(0, 0, 0), vec3(0, 1, 0), vec3(1, 1, 0), vec3(1, 0, 0), m);
    EXPECT_EQ(parts_of(s), 0u);
  }
  {
    // -0 and 0 are one position.
    Scene s;
    const uint32_t m = testing::AddMaterial(&s, "grey", vec3(0.5f), vec3(0.0f));
    std::vector<vec3> signed_zero = ball;
    for (size_t i = 0; i < signed_zero.size(); i += 2)
      for (int k = 0; k < 3; ++k)
        if (signed_zero[i][k] == 0.0f) signed_zero[i][k] = -0.0f;
    testing::AddTriangles(&s, signed_zero, m);
    EXPECT_EQ(parts_of(s), 1u);
  }
}

struct CullScene {
  Scene scene;
  Atlas atlas;
  GatherLod lod;
  std::vector<int> group_of;  // scene triangle -> its leaf's cull group
};

CullScene MakeCullScene() {
  CullScene c;
  const uint32_t grey = testing::AddMaterial(&c.scene, "grey", vec3(0.5f), vec3(0.0f));
  // Bumpy (not convex): from its own surface it sees itself in its hollows.
  testing::AddTriangles(&c.scene, BumpySphere(3000, 1.0f, vec3(0.0f, 1.2f, 0.0f)), grey);
  testing::AddQuad(&c.scene, vec3(-3, 0, -3), vec3(-3, 0, 3), vec3(3, 0, 3), vec3(3, 0, -3), grey);
  testing::Finish(&c.scene);
  AtlasOptions o;
  o.texel_size = 0.2;
  auto atlas = BuildAtlas(c.scene, o);
  EXPECT_TRUE(atlas.ok()) << atlas.status();
  c.atlas = *std::move(atlas);
  GatherLodOptions lo;
  lo.simplify = false;
  c.lod = BuildGatherLod(c.scene, c.atlas, lo);
  c.group_of.assign(c.scene.TriangleCount(), -1);
  for (size_t g = 0; g < c.lod.cull.groups.size(); ++g)
    for (int i = c.lod.cull.groups[g].first;
         i < c.lod.cull.groups[g].first + c.lod.cull.groups[g].count; ++i)
      c.group_of[c.lod.order[i]] = static_cast<int>(g);
  return c;
}

// For each eye: no ray of the hemisphere around `normal` first hits a triangle of a hidden
// group; returns the fraction of the sphere's triangles hidden.
double CheckEye(const CullScene& c, HiddenGeometry* hidden, const vec3& eye, const vec3& normal,
                int32_t own_part, std::mt19937* rng) {
  hidden->Begin(eye, normal, own_part);
  std::normal_distribution<double> g;
  int seen = 0;
  for (int r = 0; r < 400; ++r) {
    dvec3 d(g(*rng), g(*rng), g(*rng));
    if (glm::dot(d, dvec3(normal)) < 0) d = -d;
    const int hit = testing::BruteForceHit(c.scene, dvec3(eye), glm::normalize(d), 1e-9);
    if (hit < 0) continue;
    ++seen;
    EXPECT_FALSE(hidden->Hidden(c.group_of[hit]))
        << "triangle " << hit << " is the first hit of a ray from " << eye.x << "," << eye.y << ","
        << eye.z;
  }
  EXPECT_GT(seen, 0);
  int64_t hidden_tris = 0, sphere_tris = 0;
  for (size_t g2 = 0; g2 < c.lod.cull.groups.size(); ++g2) {
    const CullGeometry::Group& grp = c.lod.cull.groups[g2];
    if (c.lod.cull.part[grp.first] != 0) continue;
    sphere_tris += grp.count;
    if (hidden->Hidden(static_cast<int>(g2))) hidden_tris += grp.count;
  }
  return static_cast<double>(hidden_tris) / static_cast<double>(sphere_tris);
}

TEST(HiddenGeometry, NeverHidesWhatARaySeesFirst) {
  const CullScene c = MakeCullScene();
  ASSERT_EQ(c.lod.cull.parts.size(), 1u);  // the sphere; the floor is open
  HiddenGeometry hidden(&c.lod.cull);
  std::mt19937 rng(7);
  // Texels on the sphere (their own part): most of the sphere is behind them.
  double own = 0;
  int n_own = 0;
  for (size_t i = 0; i < c.atlas.texels.size() && n_own < 12; i += 37) {
    const Texel& t = c.atlas.texels[i];
    if (c.lod.cull.scene_part[t.triangle] != 0) continue;
    const vec3 eye = t.position + 1e-5f * t.normal;
    own += CheckEye(c, &hidden, eye, t.normal, 0, &rng);
    ++n_own;
  }
  ASSERT_EQ(n_own, 12);
  EXPECT_GT(own / n_own, 0.5);
  // Eyes outside the sphere's box, looking at it from all around (part unknown).
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  double outside = 0;
  for (int k = 0; k < 8; ++k) {
    const vec3 dir = glm::normalize(vec3(u(rng), 0.3f + std::fabs(u(rng)), u(rng)));
    const vec3 eye = vec3(0.0f, 1.2f, 0.0f) + 2.5f * dir;
    const vec3 normal =
        glm::normalize(vec3(0.0f, 1.2f, 0.0f) - eye + 0.5f * vec3(u(rng), u(rng), u(rng)));
    outside += CheckEye(c, &hidden, eye, normal, -1, &rng);
  }
  EXPECT_GT(outside / 8, 0.3);
}

TEST(HiddenGeometry, BackFacesStayWhereTheEyeMayBeInside) {
  const CullScene c = MakeCullScene();
  HiddenGeometry hidden(&c.lod.cull);
  // Inside the sphere's box but not on it (part unknown): only what lies below the base
  // plane is hidden.
  const vec3 eye(0.0f, 1.2f, 0.0f), normal(0.0f, 1.0f, 0.0f);
  hidden.Begin(eye, normal, -1);
  int64_t hidden_groups = 0;
  for (size_t g = 0; g < c.lod.cull.groups.size(); ++g) {
    if (!hidden.Hidden(static_cast<int>(g))) continue;
    ++hidden_groups;
    const CullGeometry::Group& grp = c.lod.cull.groups[g];
    for (int t = grp.first; t < grp.first + grp.count; ++t)
      for (int k = 0; k < 3; ++k)
        EXPECT_LE(glm::dot(normal, c.lod.cull.corners[3 * t + k] - eye), 0.0f) << t;
  }
  EXPECT_GT(hidden_groups, 0);
  // The same eye claiming the sphere as its own part is told its back faces are hidden: the
  // test trusts own_part, so the gatherer passes only the part of the texel's triangle.
  hidden.Begin(eye, normal, 0);
  int64_t own_hidden = 0;
  for (size_t g = 0; g < c.lod.cull.groups.size(); ++g)
    own_hidden += hidden.Hidden(static_cast<int>(g));
  EXPECT_GT(own_hidden, hidden_groups);
}

TEST(HiddenGeometry, SelectionCountsWhatItDrops) {
  const CullScene c = MakeCullScene();
  HiddenGeometry hidden(&c.lod.cull);
  const Texel& t = c.atlas.texels[c.atlas.texels.size() / 3];
  const vec3 eye = t.position + 1e-5f * t.normal;
  hidden.Begin(eye, t.normal, c.lod.cull.scene_part[t.triangle]);
  int64_t with = 0, without = 0, dropped = 0;
  LodSelection sel;
  for (const HemicubeFace& f : HemicubeFaces(t.normal)) {
    SelectLod(c.lod, eye, f, 1e-5f, 0.0f, true, &hidden, &sel);
    with += sel.triangles;
    dropped += sel.triangles_hidden;
    int64_t in_ranges = 0;
    for (const LodSelection::Range& r : sel.ranges) in_ranges += r.count;
    EXPECT_EQ(in_ranges, sel.triangles);
    SelectLod(c.lod, eye, f, 1e-5f, 0.0f, true, nullptr, &sel);
    without += sel.triangles + sel.triangles_hidden;
  }
  EXPECT_EQ(with + dropped, without);
  EXPECT_GT(dropped, 0);
}

}  // namespace
}  // namespace rad
