// The gather's level-of-detail tree (core/bake/gather_lod.h): structure, simplification whose
// borders stay within the node's error of the full geometry's (cracks between levels narrower
// than the errors), and the per-face selection.
#include "core/bake/gather_lod.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>
#include <tuple>
#include <utility>

#include "testing/procedural.h"
#include "testing/test_scenes.h"

namespace rad {
namespace {

// A bumpy sphere of about 20k triangles over a floor, its atlas at a coarse texel.
struct LodScene {
  Scene scene;
  Atlas atlas;
};

LodScene MakeScene() {
  LodScene s;
  const uint32_t grey = testing::AddMaterial(&s.scene, "grey", vec3(0.5f), vec3(0.0f));
  testing::AddTriangles(&s.scene, BumpySphere(20000, 1.0f, vec3(0.0f, 1.2f, 0.0f)), grey);
  testing::AddQuad(&s.scene, vec3(-3, 0, -3), vec3(-3, 0, 3), vec3(3, 0, 3), vec3(3, 0, -3), grey);
  testing::Finish(&s.scene);
  AtlasOptions o;
  o.texel_size = 0.05;
  auto atlas = BuildAtlas(s.scene, o);
  EXPECT_TRUE(atlas.ok()) << atlas.status();
  s.atlas = *std::move(atlas);
  return s;
}

using Edge = std::pair<std::tuple<float, float, float>, std::tuple<float, float, float>>;

// Edges (by position, undirected) used by exactly one of the triangles.
std::set<Edge> BorderEdges(const std::vector<vec3>& corners) {
  std::map<Edge, int> uses;
  for (size_t t = 0; t < corners.size(); t += 3)
    for (int k = 0; k < 3; ++k) {
      const vec3 a = corners[t + k], b = corners[t + (k + 1) % 3];
      auto ta = std::make_tuple(a.x, a.y, a.z), tb = std::make_tuple(b.x, b.y, b.z);
      ++uses[std::minmax(ta, tb)];
    }
  std::set<Edge> out;
  for (const auto& [e, n] : uses)
    if (n == 1) out.insert(e);
  return out;
}

// The distance from p to the segment ab.
float SegmentDistance(const vec3& p, const vec3& a, const vec3& b) {
  const vec3 ab = b - a;
  const float len2 = glm::dot(ab, ab);
  const float t = len2 > 0 ? std::clamp(glm::dot(p - a, ab) / len2, 0.0f, 1.0f) : 0.0f;
  return glm::length(p - (a + t * ab));
}

vec3 Point(const std::tuple<float, float, float>& t) {
  return vec3(std::get<0>(t), std::get<1>(t), std::get<2>(t));
}

// The positions of the full geometry under `n` and of its own mesh.
std::vector<vec3> FullCorners(const LodScene& s, const GatherLod& lod, const GatherLod::Node& n) {
  std::vector<vec3> out;
  for (int c = n.chunk_first; c < n.chunk_first + n.chunk_count; ++c) {
    const GatherLod::Node& leaf = lod.nodes[c];
    for (int i = leaf.first; i < leaf.first + leaf.count; ++i)
      for (int k = 0; k < 3; ++k) out.push_back(s.scene.positions[3 * lod.order[i] + k]);
  }
  return out;
}
std::vector<vec3> OwnCorners(const LodScene& s, const GatherLod& lod, const GatherLod::Node& n) {
  std::vector<vec3> out;
  for (int i = n.first; i < n.first + n.count; ++i)
    for (int k = 0; k < 3; ++k)
      out.push_back(s.scene.positions[lod.lod_corners[3 * (i - lod.full_triangles) + k]]);
  return out;
}

TEST(GatherLod, TreeCoversEveryChunkOnceAndItsBordersStayWithinTheError) {
  const LodScene s = MakeScene();
  const GatherLod lod = BuildGatherLod(s.scene, s.atlas, GatherLodOptions{});
  const int per_chunk = GatherLodOptions{}.chunk_triangles;
  const int chunks = static_cast<int>((s.scene.TriangleCount() + per_chunk - 1) / per_chunk);
  ASSERT_EQ(lod.full_triangles, static_cast<int>(s.scene.TriangleCount()));
  EXPECT_EQ(lod.root().chunk_first, 0);
  EXPECT_EQ(lod.root().chunk_count, chunks);
  EXPECT_GE(lod.levels, 3);
  int with_mesh = 0, simplified_borders = 0;
  float worst_ratio = 0;
  for (size_t i = chunks; i < lod.nodes.size(); ++i) {
    const GatherLod::Node& n = lod.nodes[i];
    ASSERT_GT(n.child_count, 0);
    int covered = n.chunk_first;
    for (int c = n.child_first; c < n.child_first + n.child_count; ++c) {
      const GatherLod::Node& child = lod.nodes[c];
      EXPECT_EQ(child.chunk_first, covered) << "node " << i;
      covered += child.chunk_count;
      EXPECT_GE(n.error, child.error);
      for (int k = 0; k < 3; ++k) {
        EXPECT_LE(n.box.lo[k], child.box.lo[k]);
        EXPECT_GE(n.box.hi[k], child.box.hi[k]);
      }
    }
    EXPECT_EQ(covered, n.chunk_first + n.chunk_count);
    if (n.count == 0) continue;
    ++with_mesh;
    const std::vector<vec3> full = FullCorners(s, lod, n), own = OwnCorners(s, lod, n);
    EXPECT_LT(own.size(), full.size() * 3 / 4) << "node " << i;
    for (const vec3& p : own)
      for (int k = 0; k < 3; ++k) {
        EXPECT_GE(p[k], n.box.lo[k]);
        EXPECT_LE(p[k], n.box.hi[k]);
      }
    // Where the node meets its neighbours (drawn at any level), its border is the full
    // geometry's within the node's error (checked here by brute force, the other way round
    // from the tree's own measure): its border vertices are the full border's, and points
    // along its border edges lie within n.error of the full border.
    const std::set<Edge> own_border = BorderEdges(own), full_border = BorderEdges(full);
    std::set<std::tuple<float, float, float>> full_vertices;
    for (const Edge& e : full_border) full_vertices.insert({e.first, e.second});
    for (const Edge& e : own_border) {
      EXPECT_TRUE(full_vertices.count(e.first) && full_vertices.count(e.second)) << "node " << i;
      for (float t : {0.25f, 0.5f, 0.75f}) {
        const vec3 q = glm::mix(Point(e.first), Point(e.second), t);
        float d = std::numeric_limits<float>::max();
        for (const Edge& f : full_border)
          d = std::min(d, SegmentDistance(q, Point(f.first), Point(f.second)));
        worst_ratio = std::max(worst_ratio, d / n.error);
        EXPECT_LE(d, n.error * 1.0001f + 1e-6f) << "node " << i << " t " << t;
      }
    }
    simplified_borders += own_border.size() < full_border.size();
  }
  std::printf(
      "borders simplified in %d of %d nodes with a mesh; farthest border point %.3f x "
      "the node's error\n",
      simplified_borders, with_mesh, worst_ratio);
  EXPECT_GT(simplified_borders, 0);
  EXPECT_GT(with_mesh, 0);
  // The coarsest mesh is a small fraction of the sphere.
  EXPECT_LT(lod.root().count, static_cast<int>(s.scene.TriangleCount()) / 8);
  // Deterministic.
  const GatherLod again = BuildGatherLod(s.scene, s.atlas, GatherLodOptions{});
  EXPECT_EQ(again.lod_corners, lod.lod_corners);
  EXPECT_EQ(again.order, lod.order);
}

TEST(GatherLod, SelectionCoversEveryChunkOnceAndKeepsTheFullMeshNearTheEye) {
  const LodScene s = MakeScene();
  const GatherLod lod = BuildGatherLod(s.scene, s.atlas, GatherLodOptions{});
  const int chunks = lod.root().chunk_count;
  LodSelection sel;
  const auto faces = HemicubeFaces(vec3(0, 1, 0));
  const vec3 on_floor(2.5f, 1e-4f, 0.0f);
  // Slope 0, no culling: the whole scene at full detail, one range.
  SelectLod(lod, on_floor, faces[0], 1e-5f, 0.0f, false, nullptr, &sel);
  ASSERT_EQ(sel.ranges.size(), 1u);
  EXPECT_EQ(sel.ranges[0].first, 0);
  EXPECT_EQ(sel.ranges[0].count, lod.full_triangles);
  EXPECT_EQ(sel.chunks_drawn, chunks);
  // From far away with a large tolerance: the root's mesh alone.
  SelectLod(lod, vec3(0, 1000, 0), HemicubeFaces(vec3(0, -1, 0))[0], 1e-5f, 1.0f, true, nullptr,
            &sel);
  ASSERT_EQ(sel.ranges.size(), 1u);
  EXPECT_EQ(sel.ranges[0].first, lod.root().first);
  EXPECT_EQ(sel.chunks_coarse, chunks);
  // Every face of eyes on the floor and on the sphere: each chunk is drawn, stood for or
  // culled exactly once, and chunks the eye touches are drawn at full detail.
  const vec3 on_sphere = s.scene.positions[0];
  for (const vec3& eye : {on_floor, on_sphere, vec3(-1.5f, 0.01f, 1.5f)})
    for (const HemicubeFace& f : HemicubeFaces(glm::normalize(vec3(0.1f, 1.0f, 0.2f))))
      for (float slope : {0.0f, 0.03f, 0.3f}) {
        SelectLod(lod, eye, f, 1e-5f, slope, true, nullptr, &sel);
        EXPECT_EQ(sel.chunks_drawn + sel.chunks_coarse + sel.chunks_culled, chunks);
        if (slope == 0) {
          EXPECT_EQ(sel.chunks_coarse, 0);
        }
        for (const LodSelection::Range& r : sel.ranges)
          for (int i = r.first; i < r.first + r.count; ++i)
            if (i >= lod.full_triangles) {
              // A simplified triangle: none of the nodes holding it contains the eye.
              const auto it = std::find_if(lod.nodes.begin(), lod.nodes.end(), [&](const auto& n) {
                return n.count > 0 && i >= n.first && i < n.first + n.count;
              });
              ASSERT_NE(it, lod.nodes.end());
              const Aabb& b = it->box;
              EXPECT_FALSE(eye.x >= b.lo.x && eye.x <= b.hi.x && eye.y >= b.lo.y &&
                           eye.y <= b.hi.y && eye.z >= b.lo.z && eye.z <= b.hi.z);
            }
      }
}

TEST(GatherLod, SeamsOfChartsAndMaterialsStaySeams) {
  // Two materials on one flat grid: a simplified mesh never joins corners of both.
  Scene scene;
  const uint32_t a = testing::AddMaterial(&scene, "a", vec3(0.5f), vec3(0.0f));
  const uint32_t b = testing::AddMaterial(&scene, "b", vec3(0.2f), vec3(0.0f));
  for (int i = 0; i < 64; ++i)
    for (int j = 0; j < 64; ++j) {
      const float x = i / 8.0f, z = j / 8.0f, d = 1 / 8.0f;
      auto y = [&](float px, float pz) {
        return vec3(px, 0.01f * std::sin(px * 3) * std::cos(pz * 2), pz);
      };
      testing::AddQuad(&scene, y(x, z), y(x, z + d), y(x + d, z + d), y(x + d, z), i < 32 ? a : b);
    }
  testing::Finish(&scene);
  AtlasOptions o;
  o.texel_size = 0.1;
  auto atlas = BuildAtlas(scene, o);
  ASSERT_TRUE(atlas.ok()) << atlas.status();
  const GatherLod lod = BuildGatherLod(scene, *atlas, GatherLodOptions{});
  int64_t checked = 0;
  for (size_t c = 0; c < lod.lod_corners.size(); c += 3) {
    const uint32_t m0 = scene.material[lod.lod_corners[c] / 3];
    EXPECT_EQ(scene.material[lod.lod_corners[c + 1] / 3], m0);
    EXPECT_EQ(scene.material[lod.lod_corners[c + 2] / 3], m0);
    ++checked;
  }
  EXPECT_GT(checked, 0);
}

}  // namespace
}  // namespace rad
