// Adaptive octree over a triangle soup: the tracer's acceleration structure.
//
// Build: the root cell is the cube around the scene's bounds. A cell with more than
// `max_leaf_triangles` triangles is split at its centre into 8 octants, down to `max_depth`.
// A triangle that straddles octant boundaries is stored in every octant it actually
// overlaps (exact test: the triangle clipped to the octant is not empty), so leaves may share
// triangles; each child keeps a tight box around the parts of its triangles inside its
// octant, which lets traversal skip the empty space of a cell. A split that leaves every
// triangle in one octant is not made (the cell becomes a leaf).
//
// Traversal: front to back (children sorted by entry distance), the 8 child boxes of a node
// tested together (SIMD), boxes robust to zero direction components (no 0 x Inf) and made
// conservative by the rounding bound of Ize 2013, triangles by the watertight test in
// core/ray.h. Closest hit and any-hit (shadow) queries.
// Thread-safety: immutable after Build; queries from any number of threads.
#pragma once

#include <cstdint>
#include <vector>

#include "core/ray.h"
#include "core/scene.h"

namespace rad {

struct OctreeOptions {
  int max_depth = 16;           // levels below the root, in [0, 24]
  int max_leaf_triangles = 64;  // a cell with more may be split (cost model), in [1, 1024]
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

class Octree {
 public:
  // Builds over scene.positions (3 corners per triangle). Uses `threads` threads for the
  // top levels (0 = hardware concurrency).
  static Octree Build(const std::vector<vec3>& positions, const OctreeOptions& options,
                      int threads = 0);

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
  std::vector<Cell> LeafCells() const;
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
  };
  View view() const;
  static constexpr int32_t kEmpty = INT32_MIN;

 private:
  std::vector<Node> nodes_;
  std::vector<Leaf> leaves_;
  std::vector<LeafTriangle> tris_;
  int32_t root_ = kEmpty;                        // a leaf or node id as in Node::child
  Aabb root_box_;                                // the triangles' bounds
  Aabb root_cell_;                               // the root cube
  std::vector<std::pair<int32_t, Cell>> cells_;  // leaf id -> cell (debug view, stats)
  OctreeStats stats_;
  friend class OctreeBuilder;
};

}  // namespace rad
