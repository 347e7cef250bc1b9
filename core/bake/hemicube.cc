#include "core/bake/hemicube.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "core/util/check.h"

namespace rad {
namespace {

uint32_t Part1By2(uint32_t x) {
  x &= 0x3ff;
  x = (x | (x << 16)) & 0x030000ff;
  x = (x | (x << 8)) & 0x0300f00f;
  x = (x | (x << 4)) & 0x030c30c3;
  x = (x | (x << 2)) & 0x09249249;
  return x;
}

}  // namespace

uint32_t MortonCode(uint32_t x, uint32_t y, uint32_t z) {
  return Part1By2(x) | (Part1By2(y) << 1) | (Part1By2(z) << 2);
}

std::array<HemicubeFace, 5> HemicubeFaces(const vec3& n) {
  vec3 t, b;
  OrthonormalBasis(n, &t, &b);
  return {HemicubeFace{b, t, n, false}, HemicubeFace{-b, n, t, true}, HemicubeFace{b, n, -t, true},
          HemicubeFace{t, n, b, true}, HemicubeFace{-t, n, -b, true}};
}

bool FaceSeesBox(const Aabb& box, const vec3& eye, const HemicubeFace& f, float near) {
  // Each plane keeps the box when the box's extreme point towards the plane's inside is
  // inside: the centre's value plus the box's reach along the plane's normal (|a| . h).
  const vec3 c = box.Center() - eye, h = 0.5f * (box.hi - box.lo);
  auto reach = [&h](const vec3& a) { return glm::dot(glm::abs(a), h); };
  const float x = glm::dot(c, f.right), y = glm::dot(c, f.up), d = glm::dot(c, f.forward);
  const float rx = reach(f.right), ry = reach(f.up), rd = reach(f.forward);
  // Small slack so boxes touching a plane are kept: at least 1e-4 (|x| + |y| + |d|) + near of
  // every point of the box.
  const float slack = 1e-4f * (std::fabs(x) + rx + std::fabs(y) + ry + std::fabs(d) + rd) + near;
  return x - d - reach(f.right - f.forward) <= slack &&           // x <= d
         -x - d - reach(f.right + f.forward) <= slack &&          // -x <= d
         y - d - reach(f.up - f.forward) <= slack &&              // y <= d
         (f.half ? y + ry >= -slack                               // y >= 0 (a half face)
                 : -y - d - reach(f.up + f.forward) <= slack) &&  // -y <= d
         d + rd >= near - slack;                                  // in front of the near plane
}

glm::mat4 FaceProjection(const HemicubeFace& f, float n) {
  glm::mat4 rot(1.0f);  // rows: right, up, -forward
  for (int k = 0; k < 3; ++k) {
    rot[k][0] = f.right[k];
    rot[k][1] = f.up[k];
    rot[k][2] = -f.forward[k];
  }
  const float l = -n, r = n, b = f.half ? 0.0f : -n, t = n;
  glm::mat4 p(0.0f);
  p[0][0] = 2 * n / (r - l);
  p[2][0] = (r + l) / (r - l);
  p[1][1] = 2 * n / (t - b);
  p[2][1] = (t + b) / (t - b);
  p[3][2] = n;
  p[2][3] = -1.0f;
  return p * rot;
}

FacePixelTest::FacePixelTest(const glm::mat4& m, const vec3& eye, int width, int height, float near)
    : s_(0.5f * static_cast<float>(width), 0.5f * static_cast<float>(height)),
      o_(s_ - 0.5f),
      width_(width),
      height_(height),
      w_min_(near * (1.0f + 1e-3f)),
      eye_(eye) {
  // clip = m * (p - eye, 1), as the vertex shader computes it (the difference first: exact for
  // points near the eye, wherever the scene lies).
  const int rows[3] = {0, 1, 3};
  for (int k = 0; k < 3; ++k) {
    const int r = rows[k];
    row_[k] = vec4(m[0][r], m[1][r], m[2][r], m[3][r]);
  }
}

namespace {

// Squared distance from p to the segment [a, b] (2D).
float SegmentDistance2(const vec2& p, const vec2& a, const vec2& b) {
  const vec2 ab = b - a, ap = p - a;
  const float len2 = glm::dot(ab, ab);
  const float t = len2 > 0 ? std::clamp(glm::dot(ap, ab) / len2, 0.0f, 1.0f) : 0.0f;
  const vec2 d = ap - t * ab;
  return glm::dot(d, d);
}

// Whether p lies in the triangle (either winding) or within `margin` of it.
bool NearTriangle(const vec2& p, const vec2* v, float margin) {
  const auto side = [](const vec2& a, const vec2& b, const vec2& q) {
    return (b.x - a.x) * (q.y - a.y) - (b.y - a.y) * (q.x - a.x);
  };
  const float s0 = side(v[0], v[1], p), s1 = side(v[1], v[2], p), s2 = side(v[2], v[0], p);
  if ((s0 >= 0 && s1 >= 0 && s2 >= 0) || (s0 <= 0 && s1 <= 0 && s2 <= 0)) return true;
  const float m2 = margin * margin;
  return SegmentDistance2(p, v[0], v[1]) <= m2 || SegmentDistance2(p, v[1], v[2]) <= m2 ||
         SegmentDistance2(p, v[2], v[0]) <= m2;
}

// The integers in [a, b] within [0, last]: first and last (first > last: none). Inputs
// beyond 2^30 in magnitude (a corner almost in the eye plane) are clamped first.
inline void Centres(float a, float b, int last, int* first, int* end) {
  constexpr float kBig = 1 << 30;
  a = std::clamp(a, -1.0f, kBig);
  b = std::clamp(b, -1.0f, kBig);
  // floor(x) for x >= -1 by truncation of x + 1; ceil(a) = -floor(-a) (a <= 2^30).
  const int ceil_a = static_cast<int>(a) + (static_cast<float>(static_cast<int>(a)) < a ? 1 : 0);
  *first = std::max(0, ceil_a);
  *end = std::min(last, static_cast<int>(b + 1.0f) - 1);
}

}  // namespace

bool FacePixelTest::MayCover(const vec3* corners) const {
  // Clip x, y, w of the corners; a corner at or behind the near plane: the clipper decides.
  float x[3], y[3], w[3];
  for (int k = 0; k < 3; ++k) {
    const vec3 p = corners[k] - eye_;
    w[k] = row_[2].x * p.x + row_[2].y * p.y + row_[2].z * p.z + row_[2].w;
    x[k] = row_[0].x * p.x + row_[0].y * p.y + row_[0].z * p.z + row_[0].w;
    y[k] = row_[1].x * p.x + row_[1].y * p.y + row_[1].z * p.z + row_[1].w;
  }
  if (!(w[0] > w_min_ && w[1] > w_min_ && w[2] > w_min_)) return true;
  // The corners in pixel coordinates shifted by half a pixel: pixel centres at integers.
  const float inv = 1.0f / (w[0] * w[1] * w[2]);
  if (!std::isfinite(inv) || inv == 0) return true;  // out of float range: let GL decide
  const float i0 = w[1] * w[2] * inv, i1 = w[0] * w[2] * inv, i2 = w[0] * w[1] * inv;
  const vec2 v[3] = {vec2(x[0] * i0, y[0] * i0) * s_ + o_, vec2(x[1] * i1, y[1] * i1) * s_ + o_,
                     vec2(x[2] * i2, y[2] * i2) * s_ + o_};
  // The centres in the bounding box widened by the margin.
  const vec2 lo = glm::min(v[0], glm::min(v[1], v[2])), hi = glm::max(v[0], glm::max(v[1], v[2]));
  int ix0, ix1, iy0, iy1;
  Centres(lo.x - kMargin, hi.x + kMargin, width_ - 1, &ix0, &ix1);
  if (ix0 > ix1) return false;
  Centres(lo.y - kMargin, hi.y + kMargin, height_ - 1, &iy0, &iy1);
  if (iy0 > iy1) return false;
  // A few: test each against the triangle itself (most small triangles cover none).
  if ((ix1 - ix0 + 1) * (iy1 - iy0 + 1) > kExactCentres) return true;
  for (int iy = iy0; iy <= iy1; ++iy)
    for (int ix = ix0; ix <= ix1; ++ix)
      if (NearTriangle(vec2(ix, iy), v, kMargin)) return true;
  return false;
}

HemicubeWeights MakeHemicubeWeights(int n) {
  RAD_CHECK_GT(n, 0);
  RAD_CHECK_EQ(n % 2, 0);
  HemicubeWeights out;
  out.width = 3 * n;
  out.height = n;
  const int w = out.width;
  std::vector<double> wd(static_cast<size_t>(w) * n, 0.0);
  const double da = (2.0 / n) * (2.0 / n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = (i + 0.5) * 2.0 / n - 1.0, y = (j + 0.5) * 2.0 / n - 1.0;
      wd[static_cast<size_t>(j) * w + i] = da / (kPi * std::pow(x * x + y * y + 1.0, 2));
    }
  for (int k = 0; k < 4; ++k) {
    const int x0 = n + (k / 2) * n, y0 = (k % 2) * (n / 2);
    for (int j = 0; j < n / 2; ++j)
      for (int i = 0; i < n; ++i) {
        const double u = (i + 0.5) * 2.0 / n - 1.0, v = (j + 0.5) * 2.0 / n;
        wd[static_cast<size_t>(y0 + j) * w + x0 + i] =
            v * da / (kPi * std::pow(u * u + v * v + 1.0, 2));
      }
  }
  for (double v : wd) out.raw_sum += v;
  out.weights.resize(wd.size());
  for (size_t i = 0; i < wd.size(); ++i) {
    out.weights[i] = static_cast<float>(wd[i] / out.raw_sum);
    out.float_sum += out.weights[i];
  }
  return out;
}

vec3 HemicubePixelDirection(const std::array<HemicubeFace, 5>& faces, int n, size_t pixel) {
  const int w = 3 * n;
  const int x = static_cast<int>(pixel % w), y = static_cast<int>(pixel / w);
  const float step = 2.0f / static_cast<float>(n);
  if (x < n) {
    const HemicubeFace& f = faces[0];
    return f.forward + ((x + 0.5f) * step - 1) * f.right + ((y + 0.5f) * step - 1) * f.up;
  }
  // Side face k at (n + (k / 2) n, (k % 2) n / 2), as the weight map.
  const int bx = (x - n) / n, by = y / (n / 2);
  const HemicubeFace& f = faces[1 + 2 * bx + by];
  const int i = x - n - bx * n, j = y - by * (n / 2);
  return f.forward + ((i + 0.5f) * step - 1) * f.right + ((j + 0.5f) * step) * f.up;
}

TriangleChunks BuildTriangleChunks(const Scene& scene, int chunk_triangles) {
  RAD_CHECK_GT(chunk_triangles, 0);
  TriangleChunks out;
  const size_t ntri = scene.TriangleCount();
  std::vector<std::pair<uint32_t, uint32_t>> keyed(ntri);
  const vec3 lo = scene.bounds.lo, ext = glm::max(scene.bounds.hi - scene.bounds.lo, vec3(1e-30f));
  for (size_t t = 0; t < ntri; ++t) {
    const vec3 c =
        (scene.positions[3 * t] + scene.positions[3 * t + 1] + scene.positions[3 * t + 2]) / 3.0f;
    const vec3 q = glm::clamp((c - lo) / ext, 0.0f, 1.0f) * 1023.0f;
    keyed[t] = {MortonCode(static_cast<uint32_t>(q.x), static_cast<uint32_t>(q.y),
                           static_cast<uint32_t>(q.z)),
                static_cast<uint32_t>(t)};
  }
  std::sort(keyed.begin(), keyed.end());
  out.order.resize(ntri);
  for (size_t i = 0; i < ntri; ++i) {
    const uint32_t t = keyed[i].second;
    out.order[i] = t;
    if (i % chunk_triangles == 0) out.chunks.push_back({Aabb(), static_cast<int>(i), 0});
    TriangleChunks::Range& ch = out.chunks.back();
    for (int k = 0; k < 3; ++k) ch.box.Extend(scene.positions[3 * t + k]);
    ++ch.count;
  }
  return out;
}

}  // namespace rad
