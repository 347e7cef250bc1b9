// Level of detail for the hemicube gather (no GL): a tree over the Morton-ordered triangle
// chunks of core/bake/hemicube.h whose inner nodes carry a simplified mesh of the geometry
// below them, and the per-face selection that draws, for each part of the scene the face can
// see, the coarsest mesh whose geometric error is under a fraction of a hemicube pixel at its
// distance. The full mesh is kept near the sample point (the nodes it lies in are at
// distance 0 and only leaves, the full geometry, have error 0).
//
// Building: corners are welded into vertices where position, texture uv, lightmap page and
// material are all equal, so texture, page and material seams are seams to the simplifier
// (meshoptimizer, edge collapses onto existing vertices: every vertex of a simplified mesh is
// a vertex of the scene). Lightmap charts are not seams (on curved surfaces they are a few
// triangles wide): a simplified triangle may span charts, so its corners keep the lightmap uv
// of the scene corner (wedge) whose triangle faces most like it, and the gather looks a
// simplified triangle's lightmap up at its nearest corner (never interpolating across charts). A
// node's mesh is the full geometry below it simplified, borders included (border vertices move
// only along the border, onto border vertices; siblings' simplified borders do not fit
// together, so their meshes cannot be a parent's input). Its error (world units) is the largest
// of meshoptimizer's, its children's and how far its border strays from the full geometry's
// (measured along the chains each border edge replaces), so where neighbours drawn at
// different levels meet, a crack is narrower than their two errors, which the selection keeps
// under lod_pixels at their distance. A node whose border cannot be matched to the full border,
// or whose simplification keeps more than `keep_fraction` of its input, has no mesh of its own
// (drawing it means drawing its children). Cost: O(n) in triangles per level, log_fanout(n /
// chunk) levels.
// Deterministic: the same scene and atlas give the same tree on every machine.
// Thread-safety: immutable after BuildGatherLod.
#pragma once

#include <cstdint>
#include <vector>

#include "core/bake/atlas.h"
#include "core/bake/gather_cull.h"
#include "core/bake/hemicube.h"
#include "core/scene/scene.h"

namespace rad {

struct GatherLodOptions {
  int chunk_triangles = 64;  // leaf size (the culling chunk), > 0
  int fanout = 8;            // children per inner node, >= 2
  bool simplify = true;      // false: inner nodes only cull (no meshes)
  double keep_fraction = 0.75;
  int cull_group_triangles = kCullGroupTriangles;  // runs of the hidden test (gather_cull.h), > 0
};

struct GatherLod {
  // Triangles are numbered in one space: [0, full_triangles) are the scene's triangles in
  // draw order (`order`), [full_triangles, full_triangles + lod_corners.size() / 3) the
  // simplified ones.
  struct Node {
    Aabb box;         // of the full geometry below (contains the node's mesh)
    float error = 0;  // world units; 0 on leaves
    int first = 0;    // the node's own mesh: triangles [first, first + count)
    int count = 0;    // 0: no mesh of its own (an inner node that did not simplify enough)
    int child_first = 0, child_count = 0;  // children in `nodes`; none on leaves
    int chunk_first = 0, chunk_count = 0;  // the leaves (chunks) below, in order
    int group_first = 0, group_count = 0;  // the own mesh's cull groups in cull.groups
  };
  std::vector<uint32_t> order;  // scene triangle of each draw-order triangle
  // Per simplified triangle corner, the scene corner (3 * triangle + k) whose position and
  // attributes it takes (of the corners at that vertex, the one whose triangle faces most
  // like the simplified triangle).
  std::vector<uint32_t> lod_corners;
  std::vector<Node> nodes;  // leaves first (node i = chunk i), then level by level; root last
  int full_triangles = 0;
  int levels = 1;     // leaves only: 1
  CullGeometry cull;  // corners, closed parts and cull groups of every triangle (gather_cull.h)

  const Node& root() const { return nodes.back(); }
  int64_t lod_triangles() const { return static_cast<int64_t>(lod_corners.size() / 3); }
};

GatherLod BuildGatherLod(const Scene& scene, const Atlas& atlas, const GatherLodOptions& options);

// What one face draws: triangle ranges (merged where adjacent) in GatherLod's numbering.
struct LodSelection {
  struct Range {
    int first = 0, count = 0;
  };
  std::vector<Range> ranges;
  int64_t chunks_drawn = 0;   // leaves drawn at full detail
  int64_t chunks_culled = 0;  // leaves outside the face (alone or under a culled node)
  int64_t chunks_coarse = 0;  // leaves stood for by a simplified mesh
  int64_t triangles = 0;      // drawn, full and simplified
  // Of the meshes selected, triangles not drawn: their cull group lies outside the face or
  // is hidden from the eye (gather_cull.h).
  int64_t triangles_hidden = 0;
};

// The face's selection from an eye at `eye`: nodes outside the face (FaceSeesBox) are culled
// unless `cull` is false; a node's own mesh is drawn when error <= max_slope x the distance
// from the eye to its box (max_slope: the tolerated error per unit distance, e.g. a fraction
// of a hemicube pixel's angle; 0 draws the full geometry), less its cull groups outside the
// face (when `cull`) and those `hidden` finds hidden (when not null; Begin() called for this
// eye). Clears `out` first.
void SelectLod(const GatherLod& lod, const vec3& eye, const HemicubeFace& face, float near,
               float max_slope, bool cull, HiddenGeometry* hidden, LodSelection* out);

}  // namespace rad
