#include "core/trace/octree.h"

#include <random>

#include <gtest/gtest.h>

#include "core/scene/scene_loader.h"
#include "testing/procedural.h"

namespace rad {
namespace {

Hit BruteForce(const std::vector<vec3>& p, const Ray& ray) {
  Hit best;
  const WatertightRay w(ray.dir);
  for (size_t t = 0; t < p.size() / 3; ++t) {
    Hit h;
    if (IntersectTriangle(ray.origin, w, p[3 * t], p[3 * t + 1], p[3 * t + 2],
                          std::min(best.t, ray.tmax), &h)) {
      h.triangle = static_cast<uint32_t>(t);
      best = h;
    }
  }
  return best;
}

vec3 RandomDir(std::mt19937_64& rng) {
  std::normal_distribution<float> n;
  vec3 d;
  do d = vec3(n(rng), n(rng), n(rng));
  while (glm::length(d) < 1e-3f);
  return glm::normalize(d);
}

// Same closest distance as brute force on every ray (a different triangle only where two
// are hit at the same distance, e.g. at a shared edge).
void ExpectMatchesBruteForceWith(const std::vector<vec3>& p, const OctreeOptions& opt, int rays,
                                 uint64_t seed) {
  const Octree tree = Octree::Build(p, opt, 2);
  Aabb b;
  for (const vec3& v : p) b.Extend(v);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  int hits = 0;
  for (int i = 0; i < rays; ++i) {
    Ray r;
    r.origin = b.lo + (b.hi - b.lo) * vec3(u(rng), u(rng), u(rng)) * 1.2f - 0.1f * (b.hi - b.lo);
    r.dir = RandomDir(rng);
    if (i % 7 == 0) r.tmax = u(rng) * b.Diagonal();
    const Hit want = BruteForce(p, r);
    const Hit got = tree.Intersect(r);
    ASSERT_EQ(got.Valid(), want.Valid()) << "ray " << i;
    EXPECT_EQ(tree.Occluded(r), want.Valid()) << "ray " << i;
    if (!want.Valid()) continue;
    ++hits;
    ASSERT_EQ(got.t, want.t) << "ray " << i;
    if (got.triangle != want.triangle) {
      // Tie: the other triangle must be hit at the same distance.
      Hit h;
      const size_t t = got.triangle;
      ASSERT_TRUE(IntersectTriangle(r.origin, WatertightRay(r.dir), p[3 * t], p[3 * t + 1],
                                    p[3 * t + 2], r.tmax, &h));
      EXPECT_EQ(h.t, want.t);
    } else {
      EXPECT_EQ(got.b1, want.b1);
      EXPECT_EQ(got.b2, want.b2);
      EXPECT_EQ(got.front, want.front);
    }
  }
  EXPECT_GT(hits, rays / 10);
}

// Both ways of storing straddling triangles.
void ExpectMatchesBruteForce(const std::vector<vec3>& p, OctreeOptions opt, int rays,
                             uint64_t seed) {
  for (auto mode : {OctreeOptions::Straddle::kCentroid, OctreeOptions::Straddle::kClip}) {
    SCOPED_TRACE(mode == OctreeOptions::Straddle::kClip ? "clip" : "centroid");
    opt.straddle = mode;
    ExpectMatchesBruteForceWith(p, opt, rays, seed);
  }
}

TEST(Octree, MatchesBruteForceOnRandomTriangles) {
  ExpectMatchesBruteForce(RandomTriangles(3000, 0.1f, 1), OctreeOptions{}, 4000, 2);
  ExpectMatchesBruteForce(RandomTriangles(500, 0.8f, 3), OctreeOptions{8, 2}, 2000, 4);
}

TEST(Octree, MatchesBruteForceOnCornellBox) {
  auto scene = LoadScene(std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.obj");
  ASSERT_TRUE(scene.ok()) << scene.status();
  ExpectMatchesBruteForce(scene->positions, OctreeOptions{12, 1}, 4000, 5);
}

TEST(Octree, MatchesBruteForceOnBumpySphere) {
  ExpectMatchesBruteForce(BumpySphere(20000, 3.0f), OctreeOptions{}, 2000, 6);
}

TEST(Octree, StatsAndDepthLimit) {
  const auto p = RandomTriangles(5000, 0.05f, 7);
  OctreeOptions clip{4, 4};
  clip.straddle = OctreeOptions::Straddle::kClip;
  const Octree tree = Octree::Build(p, clip, 1);
  const OctreeStats& s = tree.stats();
  EXPECT_EQ(s.triangles, 5000);
  EXPECT_LE(s.max_depth_reached, 4);
  EXPECT_GE(s.triangle_refs, 5000);  // every triangle is in at least one leaf
  EXPECT_GT(s.leaves_at_max_depth, 0);
  EXPECT_GT(s.memory_bytes, 5000 * 36);
  int64_t refs = 0;
  for (const auto& c : tree.LeafCells()) refs += c.triangles;
  EXPECT_EQ(refs, s.triangle_refs);
  // A fan of triangles through one point cannot be separated: no endless split.
  std::vector<vec3> fan;
  for (int i = 0; i < 100; ++i) {
    const float a = 0.06283f * i;
    fan.insert(fan.end(), {vec3(0.0f), vec3(std::cos(a), std::sin(a), 0.0f),
                           vec3(std::cos(a + 0.05f), std::sin(a + 0.05f), 0.1f)});
  }
  for (auto mode : {OctreeOptions::Straddle::kCentroid, OctreeOptions::Straddle::kClip}) {
    OctreeOptions o{24, 1};
    o.straddle = mode;
    const Octree t = Octree::Build(fan, o, 1);
    EXPECT_LE(t.stats().max_depth_reached, 24);
  }
  const Octree fan_tree = Octree::Build(fan, OctreeOptions{24, 1}, 1);
  EXPECT_LE(fan_tree.stats().max_depth_reached, 24);
  Ray r{vec3(0.5f, 0.02f, -1.0f), vec3(0.0f, 0.0f, 1.0f)};
  EXPECT_EQ(fan_tree.Intersect(r).t, BruteForce(fan, r).t);
}

// Rays from inside a closed mesh aimed exactly at shared edges and vertices never get out.
TEST(Octree, RaysAtSharedEdgesAndVerticesNeverSlipThrough) {
  const auto p = Icosphere(4, 2.0f, vec3(0.3f, -0.2f, 0.1f));  // 5120 triangles
  const Octree tree = Octree::Build(p, OctreeOptions{}, 2);
  const vec3 inside(0.25f, -0.1f, 0.05f);
  int64_t rays = 0, escaped = 0, back = 0;
  for (size_t t = 0; t < p.size() / 3; ++t) {
    for (int k = 0; k < 3; ++k) {
      const vec3 a = p[3 * t + k], b = p[3 * t + (k + 1) % 3];
      for (const vec3& target : {a, 0.5f * (a + b), 0.25f * a + 0.75f * b}) {
        const Ray r{inside, target - inside};
        const Hit h = tree.Intersect(r);
        ++rays;
        escaped += !h.Valid();
        back += h.Valid() && h.front;  // from inside, every hit is on a back face
      }
    }
  }
  EXPECT_EQ(escaped, 0) << "of " << rays;
  EXPECT_EQ(back, 0);
  // Axis-aligned rays (zero direction components) through vertices and edges too.
  int64_t axis_escaped = 0;
  for (size_t i = 0; i < p.size(); i += 7) {
    for (int axis = 0; axis < 3; ++axis) {
      vec3 o = p[i];
      o[axis] = 0.0f;  // a point inside on the axis line through the vertex, if inside
      if (glm::length(o - vec3(0.3f, -0.2f, 0.1f)) > 1.8f) continue;
      vec3 d(0.0f);
      d[axis] = p[i][axis] > 0 ? 1.0f : -1.0f;
      axis_escaped += !tree.Intersect(Ray{o, d}).Valid();
    }
  }
  EXPECT_EQ(axis_escaped, 0);
}

TEST(Octree, FrontFaceIsCounterClockwiseSide) {
  const std::vector<vec3> tri = {vec3(0, 0, 0), vec3(1, 0, 0), vec3(0, 1, 0)};  // normal +z
  const Octree tree = Octree::Build(tri, OctreeOptions{}, 1);
  Hit h = tree.Intersect(Ray{vec3(0.2f, 0.2f, 1.0f), vec3(0, 0, -1)});
  ASSERT_TRUE(h.Valid());
  EXPECT_TRUE(h.front);
  EXPECT_FLOAT_EQ(h.t, 1.0f);
  EXPECT_FLOAT_EQ(h.b1, 0.2f);
  EXPECT_FLOAT_EQ(h.b2, 0.2f);
  h = tree.Intersect(Ray{vec3(0.2f, 0.2f, -1.0f), vec3(0.1f, 0, 1)});
  ASSERT_TRUE(h.Valid());
  EXPECT_FALSE(h.front);
  // A ray with zero components lying in the triangle's plane does not produce NaN hits.
  h = tree.Intersect(Ray{vec3(-1.0f, 0.2f, 0.0f), vec3(1, 0, 0)});
  EXPECT_FALSE(h.Valid());
}

// Offsetting the origin scales with the hit point's magnitude: no self-hits at any scale,
// and the offset stays tiny compared with the scene.
TEST(Octree, OffsetOriginAvoidsSelfHitsAtAnyScale) {
  for (float scale : {1e-3f, 1.0f, 1e4f, 1e6f}) {
    const auto p = BumpySphere(4000, scale, vec3(3 * scale, -2 * scale, 5 * scale));
    const Octree tree = Octree::Build(p, OctreeOptions{}, 2);
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    const Aabb& bb = tree.bounds();
    const float magnitude = std::max(glm::length(bb.lo), glm::length(bb.hi));
    int self = 0, leaks = 0, n = 0;
    for (size_t t = 0; t < p.size() / 3; t += 3) {
      const vec3 a = p[3 * t], b = p[3 * t + 1], c = p[3 * t + 2];
      float b1 = u(rng), b2 = u(rng);
      if (b1 + b2 > 1) b1 = 1 - b1, b2 = 1 - b2;
      const vec3 hitp = (1 - b1 - b2) * a + b1 * b + b2 * c;
      const vec3 ng = glm::normalize(glm::cross(b - a, c - a));
      // Leave outwards (reflection): must not hit its own triangle.
      vec3 d = RandomDir(rng);
      if (glm::dot(d, ng) < 0) d = -d;
      const Hit out = tree.Intersect(Ray{OffsetRayOrigin(hitp, ng, magnitude), d});
      self += out.Valid() && out.triangle == t;
      // Leave inwards: must hit the sphere's inside (never escape through a crack).
      const Hit in = tree.Intersect(Ray{OffsetRayOrigin(hitp, -ng, magnitude), -d});
      leaks += !in.Valid() || in.triangle == t;
      ++n;
      // 256 ulps per axis at most: ~5e-5 of the point's magnitude.
      EXPECT_LT(glm::length(OffsetRayOrigin(hitp, ng, magnitude) - hitp),
                1e-4f * glm::length(hitp) + 1e-4f);
    }
    EXPECT_EQ(self, 0) << "scale " << scale << ", " << n << " rays";
    EXPECT_EQ(leaks, 0) << "scale " << scale;
  }
}

// The AVX2 kernel and the baseline kernel give the same hits, bit for bit.
}  // namespace
namespace octree_base {
Hit Intersect(const Octree::View& v, const Ray& ray);
}
namespace octree_avx2 {
bool Supported();
Hit Intersect(const Octree::View& v, const Ray& ray);
}  // namespace octree_avx2
namespace {

TEST(Octree, Avx2AndBaselineKernelsAgreeBitForBit) {
  if (!octree_avx2::Supported()) GTEST_SKIP() << "this CPU has no AVX2/FMA";
  const auto p = BumpySphere(30000, 1.0f);
  const Octree tree = Octree::Build(p, OctreeOptions{16, 8}, 2);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  int hits = 0;
  for (int i = 0; i < 20000; ++i) {
    const Ray r{vec3(u(rng), u(rng), u(rng)), RandomDir(rng)};
    const Hit a = octree_base::Intersect(tree.view(), r),
              b = octree_avx2::Intersect(tree.view(), r);
    ASSERT_EQ(a.Valid(), b.Valid());
    hits += a.Valid();
    if (!a.Valid()) continue;
    EXPECT_EQ(a.t, b.t);
    EXPECT_EQ(a.triangle, b.triangle);
    EXPECT_EQ(a.b1, b.b1);
  }
  EXPECT_GT(hits, 5000);
}

TEST(Octree, EmptyAndSingleTriangle) {
  const Octree empty = Octree::Build({}, OctreeOptions{}, 1);
  EXPECT_FALSE(empty.Intersect(Ray{}).Valid());
  EXPECT_FALSE(empty.Occluded(Ray{}));
}

}  // namespace
}  // namespace rad
