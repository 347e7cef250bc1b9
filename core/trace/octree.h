// Adaptive octree over a triangle soup: the tracer's acceleration structure.
//
// Build: the root cell is the cube around the scene's bounds. A cell with more than
// `max_leaf_triangles` triangles is split at its centre into 8 octants when a surface-area
// cost model says it pays (always above 8x that count), down to `max_depth`. Straddling
// triangles (OctreeOptions::straddle): by default each triangle is stored once, in the
// octant of its bounding-box centre, and that child's box grows to hold it (child boxes
// may overlap); kClip stores it in every octant it overlaps (exact clip test), with boxes
// around the clipped parts. Every child keeps a tight box, so traversal skips the empty
// space of a cell. A split that leaves every triangle in several octants at once (a fan
// through one point, kClip) is not made.
//
// Traversal: front to back (children sorted by entry distance), the 8 child boxes of a node
// tested together (SIMD), boxes robust to zero direction components (no 0 x Inf) and made
// conservative by the rounding bound of Ize 2013, triangles by the watertight test in
// core/trace/ray.h. Closest hit and any-hit (shadow) queries.
// Thread-safety: immutable after Build; queries from any number of threads.
#pragma once

#include <cstdint>
#include <vector>

#include "core/scene/scene.h"
#include "core/trace/ray.h"

namespace rad {

struct OctreeOptions {
  int max_depth = 16;           // levels below the root, in [0, 24]
  int max_leaf_triangles = 32;  // a cell with more may be split (cost model), in [1, 1024]
  // How a triangle that straddles octant boundaries is stored:
  // kClip: in every octant it overlaps (references duplicated; child boxes hold the clipped
  //        parts, so they never overlap);
  // kCentroid: once, in the octant of its bounding-box centre; that child's box grows to
  //        hold the whole triangle (boxes may overlap, like a BVH's).
  enum class Straddle { kClip, kCentroid };
  Straddle straddle = Straddle::kCentroid;  // measured faster and smaller (docs/benchmarks.md)
};

struct OctreeStats {
  int64_t triangles = 0;
  int64_t inner_nodes = 0;
  int64_t leaves = 0;
  int64_t empty_children = 0;  // octants with no triangle (never visited)
  int64_t triangle_refs = 0;   // leaf entries (a straddling triangle counts once per leaf)
  int max_depth_reached = 0;
  double mean_leaf_depth = 0;  // weighted by leaf
  int max_leaf_size = 0;
  int64_t leaves_at_max_depth = 0;  // leaves the depth limit stopped (may hold many triangles)
  int64_t memory_bytes = 0;         // nodes + leaf triangle data
  double build_seconds = 0;
};

// Which ray hits count: after the watertight test finds a hit, accept(ctx, triangle, b1, b2,
// front) may reject it (an alpha mask's hole, the back of a double-sided triangle), and the
// ray goes on as if the triangle were not there. Must be thread-safe and pure.
struct HitFilter {
  bool (*accept)(const void* ctx, uint32_t triangle, float b1, float b2, bool front) = nullptr;
  const void* ctx = nullptr;
};

// The filter of a scene's surfaces (Scene::SeenAt: alpha masks' holes and the backs of
// double-sided triangles are not hits); `scene` must outlive the octree's use.
HitFilter SceneHitFilter(const Scene& scene);

class Octree {
 public:
  // Builds over scene.positions (3 corners per triangle). Uses `threads` threads for the
  // top levels (0 = hardware concurrency).
  static Octree Build(const std::vector<vec3>& positions, const OctreeOptions& options,
                      int threads = 0);

  // Hits the filter rejects are not hits (set before any query; ctx must outlive the octree's
  // use). Default: every hit counts.
  void SetHitFilter(const HitFilter& filter) { filter_ = filter; }
  // Closest hit with t in (0, ray.tmax).
  Hit Intersect(const Ray& ray) const;
  // Whether anything is hit with t in (0, ray.tmax).
  bool Occluded(const Ray& ray) const;

  const OctreeStats& stats() const { return stats_; }
  const Aabb& bounds() const { return root_box_; }

  // Cells for the debug view: the leaf cells (octant boxes, not tight boxes) with depth.
  struct Cell {
    Aabb box;
    int depth = 0;
    int triangles = 0;
  };
  const std::vector<Cell>& LeafCells() const { return cells_; }  // index = leaf id
  // The leaf cell (octant box, depth, triangle count) containing p; false outside the tree
  // or in an empty octant.
  bool LocateLeaf(const vec3& p, Cell* cell) const;

  // Internal layout, public for the builder in octree.cc.
  struct Node {
    // Children's tight boxes, structure of arrays for 8-wide tests; an empty child has
    // lo = +inf, hi = -inf (never hit).
    float lo[3][8];
    float hi[3][8];
    // >= 0: inner node index; < 0: leaf ~index into leaves_; empty children: kEmpty.
    int32_t child[8];
  };
  struct Leaf {
    uint32_t first = 0;  // first packet in tris_
    uint32_t count = 0;  // triangles (packets: (count + 7) / 8)
  };
  // Eight triangles of a leaf, structure of arrays for 8-wide watertight tests:
  // v[corner][axis][lane]. Unused lanes hold NaN vertices (never hit) and id ~0.
  struct LeafTriangle {
    float v[3][3][8];
    uint32_t id[8];
  };
  // What the traversal kernels read (octree_traverse.inc).
  struct View {
    const Node* nodes;
    const Leaf* leaves;
    const LeafTriangle* tris;
    int32_t root;
    Aabb root_box;
    HitFilter filter;
  };
  View view() const;
  static constexpr int32_t kEmpty = INT32_MIN;

 private:
  std::vector<Node> nodes_;
  std::vector<Leaf> leaves_;
  std::vector<LeafTriangle> tris_;
  int32_t root_ = kEmpty;    // a leaf or node id as in Node::child
  Aabb root_box_;            // the triangles' bounds
  Aabb root_cell_;           // the root cube
  std::vector<Cell> cells_;  // per leaf (debug view, stats)
  HitFilter filter_;
  OctreeStats stats_;
  friend class OctreeBuilder;
};

}  // namespace rad
