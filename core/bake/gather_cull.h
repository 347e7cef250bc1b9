// Hidden geometry for the hemicube gather (no GL): triangles no face of a hemicube can show,
// found on the CPU so they are never submitted (on llvmpipe every submitted triangle costs
// vertex shading, clipping and setup on one thread, whether or not it covers a pixel).
//
// A triangle is hidden from an eye at E with hemicube normal n when
// - it lies entirely at or below the hemicube's base plane (n . (v - E) <= 0 at its three
//   corners): the five faces only see the open half-space above it; or
// - it faces away from E (its plane puts E on its back side) and belongs to a **closed part**
//   whose air side E is on: a connected mesh in which every edge is shared by exactly two
//   triangles with opposite windings (watertight and consistently oriented), all of one-sided
//   materials without alpha masks. A ray from the air side enters such a mesh through a front
//   face first, so its back faces are always behind its front faces: culling them changes no
//   pixel. The air side is the side the normals point into (outside for a positive signed
//   volume, inside for a negative one). E is known to be on it when the sample point lies on
//   the part itself (the gatherer offsets E along the normal), or, for an outward part, when E
//   is outside the part's bounding box; otherwise the part's back faces are drawn.
// Exact up to float rounding: a triangle seen edge-on (|E - v0| |normal| x 1e-6 or closer to
// its plane) is drawn.
//
// Cull groups: every mesh a GatherLod node draws (a leaf's full triangles, an inner node's
// simplified mesh) is cut into runs of up to kCullGroupTriangles triangles in draw order
// (Morton order keeps them compact), each with its bounding box: the face test and the hidden
// test take or drop a run at once. A simplified triangle counts as part of a closed part only
// when its three corners come from that part's triangles.
#pragma once

#include <cstdint>
#include <vector>

#include "core/scene/scene.h"
#include "core/util/math.h"

namespace rad {

inline constexpr int kCullGroupTriangles = 8;

struct ClosedParts {
  std::vector<int32_t> of_triangle;  // scene triangle -> its closed part, -1 where none
  struct Part {
    Aabb box;
    bool outward = true;  // signed volume > 0: the air side is outside
    int64_t triangles = 0;
  };
  std::vector<Part> parts;
};

// Connected components by shared edges (corners with equal positions are one vertex; -0 and 0
// are equal); a component is a closed part when every edge has exactly two uses in opposite
// directions, no triangle is degenerate, no material is double-sided or masked, and its signed
// volume is not ~0 (|V| > 1e-9 x box diagonal^3). O(n log n) in triangles.
ClosedParts FindClosedParts(const Scene& scene);

// What the hidden test needs of the geometry a gather draws, in GatherLod's triangle numbering
// (full triangles in draw order, then the simplified ones): three corner positions each, its
// closed part, and the cull groups.
struct CullGeometry {
  struct Group {
    Aabb box;
    int first = 0, count = 0;  // triangles [first, first + count)
  };
  std::vector<vec3> corners;        // 3 per triangle
  std::vector<vec3> normals;        // per triangle, (v1 - v0) x (v2 - v0): not normalised
  std::vector<int32_t> part;        // per triangle, -1: none
  std::vector<int32_t> scene_part;  // per scene triangle (ClosedParts::of_triangle)
  std::vector<ClosedParts::Part> parts;
  std::vector<Group> groups;
};

// Per hemicube (one thread): which cull groups are hidden from its eye, memoised across the
// five faces. Begin() starts a hemicube; Hidden(g) is then O(group size) the first time.
class HiddenGeometry {
 public:
  explicit HiddenGeometry(const CullGeometry* geometry);
  // eye: the offset eye; normal: unit; own_part: the closed part of the triangle the sample
  // point lies on (-1: none or unknown).
  void Begin(const vec3& eye, const vec3& normal, int32_t own_part);
  bool Hidden(int group);

 private:
  bool AirSide(int32_t part);
  bool Test(const CullGeometry::Group& g);

  const CullGeometry* geo_;
  vec3 eye_{0.0f}, normal_{0.0f};
  int32_t own_part_ = -1;
  uint32_t stamp_ = 0;
  std::vector<uint32_t> group_stamp_, part_stamp_;
  std::vector<uint8_t> group_hidden_, part_air_;
};

}  // namespace rad
