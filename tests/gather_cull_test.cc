// Hidden geometry for the gather (core/bake/gather_cull.h): which meshes are closed parts, and
// that the hidden test never drops a triangle some ray from the eye sees first (checked by
// brute-force ray casting in double precision, an oracle independent of the test's planes);
// and the pixel test (core/bake/hemicube.h, FacePixelTest) against rays through pixel centres.
#include "core/bake/gather_cull.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <utility>
#include <vector>

#include "core/bake/gather_lod.h"
#include "core/bake/hemicube.h"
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

TEST(FacePixelTest, KeepsEveryTriangleThatCoversAPixelCentre) {
  // Reference: the rays through the face's pixel centres (from its basis, not its matrix)
  // against each triangle in double. Random small triangles (a hundredth of a pixel to a few
  // pixels) around the eye at three scales, and a metre-sized neighbourhood 37 km from the
  // origin, on every face of a tilted hemicube.
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const int n = 32;
  const std::pair<float, vec3> cases[] = {
      {1e-3f, vec3(0.0f)}, {1.0f, vec3(0.0f)}, {1e4f, vec3(0.0f)}, {1.0f, vec3(3e4f, -2e4f, 1e4f)}};
  for (const auto& [scale, origin] : cases) {
    const vec3 normal = glm::normalize(vec3(0.3f, 1.0f, -0.2f));
    const vec3 eye = origin + scale * vec3(0.1f, 0.2f, 0.3f);
    const float near = 1e-6f * scale;
    const auto faces = HemicubeFaces(normal);
    int64_t covering = 0, empty = 0, empty_dropped = 0;
    for (int f = 0; f < 5; ++f) {
      const HemicubeFace& face = faces[f];
      const int height = face.half ? n / 2 : n;
      const FacePixelTest test(FaceProjection(face, near), eye, n, height, near);
      for (int t = 0; t < 2000; ++t) {
        // In (or just beside) the face's frustum, a hundredth of a pixel to three pixels wide.
        const float dist = scale * (0.525f + 0.475f * u(rng));
        const float a = 1.2f * u(rng), b = face.half ? 0.6f + 0.7f * u(rng) : 1.2f * u(rng);
        const vec3 centre = eye + dist * (a * face.right + b * face.up + face.forward);
        const float size = dist * (2.0f / n) * std::pow(10.0f, -2.0f + 1.25f * (u(rng) + 1.0f));
        vec3 v[3];
        for (vec3& c : v) c = centre + size * vec3(u(rng), u(rng), u(rng));  // rounded to float
        bool covers = false;
        for (int j = 0; j < height && !covers; ++j)
          for (int i = 0; i < n && !covers; ++i) {
            const double x = (i + 0.5) * 2.0 / n - 1.0;
            const double y = face.half ? (j + 0.5) * 2.0 / n : (j + 0.5) * 2.0 / n - 1.0;
            const dvec3 d = x * dvec3(face.right) + y * dvec3(face.up) + dvec3(face.forward);
            covers =
                testing::RayTriangleT(dvec3(eye), d, dvec3(v[0]), dvec3(v[1]), dvec3(v[2])) > 0;
          }
        const bool kept = test.MayCover(v);
        if (covers) {
          ++covering;
          EXPECT_TRUE(kept) << "scale " << scale << " origin " << origin.x << " face " << f
                            << " triangle " << t;
        } else {
          ++empty;
          empty_dropped += kept ? 0 : 1;
        }
      }
    }
    std::printf("scale %g, origin %g: %lld triangles cover a centre, %lld of %lld others dropped\n",
                scale, origin.x, static_cast<long long>(covering),
                static_cast<long long>(empty_dropped), static_cast<long long>(empty));
    EXPECT_GT(covering, 200);
    // Most triangles that cover no centre are dropped (the rest lie within the margin of one,
    // or reach the near plane).
    EXPECT_GT(empty_dropped, 0.97 * static_cast<double>(empty))
        << "scale " << scale << " origin " << origin.x;
  }
}

TEST(FacePixelTest, LeavesTrianglesAtTheNearPlaneToTheClipper) {
  const auto faces = HemicubeFaces(vec3(0, 0, 1));
  const float near = 1e-3f;
  const FacePixelTest test(FaceProjection(faces[0], near), vec3(0.0f), 32, 32, near);
  // A tiny triangle just in front of the near plane is tested; one with a corner behind the eye
  // (or at the near plane) is kept whatever it covers.
  const vec3 gap[3] = {{0.013f, 0.013f, 1.0f}, {0.0131f, 0.013f, 1.0f}, {0.013f, 0.0131f, 1.0f}};
  EXPECT_FALSE(test.MayCover(gap));  // between the centres at x, y = +-1/32 and 3/32
  const vec3 behind[3] = {{0.013f, 0.013f, 1.0f}, {0.0131f, 0.013f, 1.0f}, {0.013f, 0.013f, -1.0f}};
  EXPECT_TRUE(test.MayCover(behind));
  const vec3 at_near[3] = {{1e-5f, 1e-5f, near}, {2e-5f, 1e-5f, near}, {1e-5f, 2e-5f, near}};
  EXPECT_TRUE(test.MayCover(at_near));
  // Outside the viewport: nothing to cover.
  const vec3 outside[3] = {{3.0f, 0.0f, 1.0f}, {3.5f, 0.0f, 1.0f}, {3.0f, 0.5f, 1.0f}};
  EXPECT_FALSE(test.MayCover(outside));
}

}  // namespace
}  // namespace rad
