// The geometry of a hemicube, as pure math (no GL): the five faces' view bases, their
// projection matrices, the conservative frustum test used to cull triangle chunks, the pixel
// test that drops triangles covering no pixel centre, the normalised delta-form-factor weight
// map, and the Morton-ordered chunks of triangles the gatherer draws. The GL gatherer
// (worker/bake/gl_gatherer.cc) renders with these; the unit tests check them against the closed
// forms of docs/references.md ("Hemicube facts").
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/scene/scene.h"
#include "core/util/math.h"

namespace rad {

// A hemicube face: view basis and whether it is a half face (side faces keep y >= 0, the
// half towards the normal).
struct HemicubeFace {
  vec3 right, up, forward;
  bool half;
};

// The front face (looking along n) and the four side half-faces. Each basis is right-handed
// with right x up = -forward (GL view space), so winding and gl_FrontFacing are preserved.
std::array<HemicubeFace, 5> HemicubeFaces(const vec3& n);

// Conservative frustum test of a box against a face seen from `eye` with near plane `near`:
// false only when the box lies entirely outside the face's frustum.
bool FaceSeesBox(const Aabb& box, const vec3& eye, const HemicubeFace& f, float near);

// Projection * rotation of a face for an eye at the origin: reversed Z with an infinite far
// plane, depth in [0, 1] (glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE)); a half face maps its
// y in [0, 1] to the full viewport.
glm::mat4 FaceProjection(const HemicubeFace& f, float near);

// Which pixel centres of a face's viewport a triangle may cover, so that the gatherer need not
// submit triangles the rasteriser would draw no fragment of (GL rasterises a triangle only at
// the pixel centres inside it; on llvmpipe a submitted triangle costs vertex shading, clipping
// and setup whether or not it covers one). Conservative: false only when no pixel centre
// (i + 0.5, j + 0.5), 0 <= i < width, 0 <= j < height, lies within kMargin pixels of the
// triangle, which is wider than the rasteriser's vertex snapping (1/256 pixel on llvmpipe) and
// the float rounding between this and the vertex shader. Triangles reaching the near plane (or
// behind the eye) are kept: the clipper decides those.
class FacePixelTest {
 public:
  static constexpr float kMargin = 1.0f / 64;
  // Up to this many centres in the triangle's bounding box are tested one by one; more: kept.
  static constexpr int kExactCentres = 16;
  // m: FaceProjection(face, near); eye: the hemicube's eye; the face's viewport in pixels.
  FacePixelTest(const glm::mat4& m, const vec3& eye, int width, int height, float near);
  bool MayCover(const vec3* corners) const;  // the triangle's three corners

 private:
  vec4 row_[3];             // x, y, w rows of m
  vec2 s_{0.0f}, o_{0.0f};  // NDC to pixel centre coordinates: p = ndc * s + o (o = s - 0.5)
  int width_ = 0, height_ = 0;
  float w_min_ = 0;  // a corner's w at or under this: kept (near plane)
  vec3 eye_{0.0f};
};

// The weight map of an N x N hemicube laid out as 3N x N (front face at x in [0, N), the four
// side half-faces as N x N/2 blocks beside it): delta form factors (top face
// dA/(pi (x^2+y^2+1)^2), side faces z dA/(pi (x^2+z^2+1)^2)) normalised in double so they sum
// to 1, stored as float; `float_sum` is the double sum of the stored floats, which the
// gatherer divides out after its reduction. `raw_sum` is the sum before normalisation
// (1 + 0.542/N^2 by the references).
struct HemicubeWeights {
  int width = 0, height = 0;  // 3N x N
  std::vector<float> weights;
  double float_sum = 0;
  double raw_sum = 0;
};
HemicubeWeights MakeHemicubeWeights(int n);

// The direction (not normalised) a pixel of that 3N x N layout looks along, pixel index
// y * 3N + x with y = 0 the bottom row (as the weight map and GL's readback).
vec3 HemicubePixelDirection(const std::array<HemicubeFace, 5>& faces, int n, size_t pixel);

// Triangles sorted by the Morton code of their centroids (10 bits per axis over the scene's
// bounds), cut into chunks of `chunk_triangles` with bounding boxes: the leaves of the
// gather's culling and level-of-detail tree (core/bake/gather_lod.h).
struct TriangleChunks {
  struct Range {
    Aabb box;
    int first = 0, count = 0;  // triangles
  };
  std::vector<uint32_t> order;  // scene triangle index, in draw order
  std::vector<Range> chunks;
};
TriangleChunks BuildTriangleChunks(const Scene& scene, int chunk_triangles);

// Interleaves the low 10 bits of x, y, z (x lowest): a 30-bit Morton code.
uint32_t MortonCode(uint32_t x, uint32_t y, uint32_t z);

}  // namespace rad
