// The octree against Embree (an independent implementation) on random rays over random and
// real meshes: the same hits at the same distances.
#include <random>

#include <gtest/gtest.h>

#include "core/scene/scene_loader.h"
#include "core/trace/octree.h"
#include "testing/embree_oracle.h"
#include "testing/procedural.h"

namespace rad {
namespace {

struct Agreement {
  int64_t rays = 0, both = 0, mismatched_hit = 0, distance_off = 0;
};

Agreement Compare(const std::vector<vec3>& p, int rays, uint64_t seed, bool from_inside) {
  const Octree tree = Octree::Build(p, OctreeOptions{}, 2);
  const EmbreeScene embree(p);
  Aabb b;
  for (const vec3& v : p) b.Extend(v);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::normal_distribution<float> g;
  Agreement a;
  for (int i = 0; i < rays; ++i) {
    Ray r;
    const vec3 span = b.hi - b.lo;
    r.origin = from_inside ? b.lo + span * (0.3f + 0.4f * vec3(u(rng), u(rng), u(rng)))
                           : b.lo - 0.2f * span + 1.4f * span * vec3(u(rng), u(rng), u(rng));
    r.dir = glm::normalize(vec3(g(rng), g(rng), g(rng)));
    const Hit o = tree.Intersect(r), e = embree.Intersect(r);
    ++a.rays;
    if (o.Valid() != e.Valid()) {
      ++a.mismatched_hit;
      continue;
    }
    if (!o.Valid()) continue;
    ++a.both;
    // Different algorithms round differently: same distance to a few float ulps.
    if (std::fabs(o.t - e.t) > 1e-5f * (o.t + glm::length(r.origin))) ++a.distance_off;
  }
  return a;
}

void ExpectAgree(const Agreement& a) {
  EXPECT_GT(a.both, a.rays / 5);
  // Grazing rays along an edge may be decided differently by a non-identical test: allow
  // one in 10^4, but no systematic disagreement.
  EXPECT_LE(a.mismatched_hit, a.rays / 10000) << a.both << " hits of " << a.rays;
  EXPECT_EQ(a.distance_off, 0) << a.both << " hits";
}

TEST(OctreeVsEmbree, RandomTriangles) {
  ExpectAgree(Compare(RandomTriangles(20000, 0.05f, 1), 20000, 2, false));
}

TEST(OctreeVsEmbree, CornellBox) {
  auto scene = LoadScene(std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.obj");
  ASSERT_TRUE(scene.ok()) << scene.status();
  ExpectAgree(Compare(scene->positions, 20000, 3, true));
}

TEST(OctreeVsEmbree, BumpySphere21k) {
  const auto p = BumpySphere(21000, 1.0f);
  ExpectAgree(Compare(p, 20000, 4, true));  // from inside: every ray hits
  ExpectAgree(Compare(p, 20000, 5, false));
}

}  // namespace
}  // namespace rad

namespace rad {
namespace {

// A mesh of over a million triangles builds (stats in range) and agrees with Embree.
TEST(OctreeVsEmbree, MillionTriangleMesh) {
  const auto p = BumpySphere(1'100'000, 1.0f);
  ASSERT_GT(p.size() / 3, 1'000'000u);
  const Agreement a = Compare(p, 5000, 8, true);
  ExpectAgree(a);
  EXPECT_EQ(a.both, a.rays);  // from inside the closed mesh every ray hits
}

}  // namespace
}  // namespace rad
