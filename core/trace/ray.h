// Rays, the watertight ray-triangle test (Woop, Benthin, Wald 2013) and the scale-aware
// secondary-ray origin offset (Waechter and Binder, Ray Tracing Gems ch. 6).
// Shared by the octree, the brute-force reference in tests and the tracer.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "core/util/math.h"

namespace rad {

struct Ray {
  vec3 origin{0.0f};
  vec3 dir{0.0f, 0.0f, 1.0f};  // any length > 0; t is in units of |dir|
  float tmax = std::numeric_limits<float>::infinity();
};

struct Hit {
  float t = std::numeric_limits<float>::infinity();
  uint32_t triangle = ~0u;
  float b1 = 0, b2 = 0;  // barycentrics of corners 1 and 2 (corner 0 has 1 - b1 - b2)
  bool front = false;    // the ray arrived on the counter-clockwise (front) side
  bool Valid() const { return triangle != ~0u; }
};

// Per-ray constants of the watertight test: the dominant axis becomes z, the ray is sheared
// onto it. Axis order is swapped for negative z so the winding (front/back) is preserved.
struct WatertightRay {
  int kx = 0, ky = 1, kz = 2;
  float sx = 0, sy = 0, sz = 1;
  explicit WatertightRay(const vec3& d) {
    const vec3 a = glm::abs(d);
    kz = a.x > a.y ? (a.x > a.z ? 0 : 2) : (a.y > a.z ? 1 : 2);
    kx = (kz + 1) % 3;
    ky = (kx + 1) % 3;
    if (d[kz] < 0) std::swap(kx, ky);
    sx = d[kx] / d[kz];
    sy = d[ky] / d[kz];
    sz = 1.0f / d[kz];
  }
};

// Intersects the triangle (p0, p1, p2) for t in (0, tmax). On a hit fills `hit` (not its
// triangle index) and returns true. Edges and vertices shared by two triangles are hit by at
// least one of them: the edge functions fall back to double precision when a float result
// is exactly zero, as the paper prescribes.
inline bool IntersectTriangle(const vec3& org, const WatertightRay& w, const vec3& p0,
                              const vec3& p1, const vec3& p2, float tmax, Hit* hit) {
  const vec3 a = p0 - org, b = p1 - org, c = p2 - org;
  const float ax = a[w.kx] - w.sx * a[w.kz], ay = a[w.ky] - w.sy * a[w.kz];
  const float bx = b[w.kx] - w.sx * b[w.kz], by = b[w.ky] - w.sy * b[w.kz];
  const float cx = c[w.kx] - w.sx * c[w.kz], cy = c[w.ky] - w.sy * c[w.kz];
  float u = cx * by - cy * bx;
  float v = ax * cy - ay * cx;
  float ww = bx * ay - by * ax;
  if (u == 0.0f || v == 0.0f || ww == 0.0f) {
    u = static_cast<float>(static_cast<double>(cx) * by - static_cast<double>(cy) * bx);
    v = static_cast<float>(static_cast<double>(ax) * cy - static_cast<double>(ay) * cx);
    ww = static_cast<float>(static_cast<double>(bx) * ay - static_cast<double>(by) * ax);
  }
  if ((u < 0 || v < 0 || ww < 0) && (u > 0 || v > 0 || ww > 0)) return false;
  const float det = u + v + ww;
  if (det == 0.0f) return false;
  const float az = w.sz * a[w.kz], bz = w.sz * b[w.kz], cz = w.sz * c[w.kz];
  const float t_scaled = u * az + v * bz + ww * cz;
  // t = t_scaled / det must be in (0, tmax); compare without dividing (sign of det).
  if (det < 0 ? (t_scaled >= 0 || t_scaled < tmax * det) : (t_scaled <= 0 || t_scaled > tmax * det))
    return false;
  const float inv = 1.0f / det;
  const float t = t_scaled * inv;
  if (!(t > 0.0f) || !(t < tmax)) return false;
  hit->t = t;
  hit->b1 = v * inv;
  hit->b2 = ww * inv;
  // det > 0: the triangle's corners wind clockwise in the sheared frame seen along +z, i.e.
  // counter-clockwise seen from the ray's origin: the front face.
  hit->front = det > 0;
  return true;
}

// Origin for a ray leaving a surface point `p` with geometric normal `n` (unit, pointing to
// the side the ray leaves on): moves p by up to 256 float ulps of its own magnitude along n,
// so the offset scales with the coordinates (a fixed epsilon fails at 1e4). Where a
// coordinate is near 0 (under scene_scale / 32) ulps vanish and an absolute offset of
// scene_scale / 65536 takes over. scene_scale is the scene's largest |coordinate| (the
// paper's constants are the case scene_scale = 1; a 1 mm object needs a smaller one).
inline vec3 OffsetRayOrigin(const vec3& p, const vec3& n, float scene_scale = 1.0f);

// OffsetRayOrigin's scene_scale for a scene with these bounds: the longer of its corners' position
// vectors (at least its largest |coordinate|).
inline float SceneScale(const Aabb& bounds) {
  return std::max({glm::length(bounds.lo), glm::length(bounds.hi), 1e-30f});
}

inline vec3 OffsetRayOrigin(const vec3& p, const vec3& n, float scene_scale) {
  const float kOrigin = scene_scale / 32.0f, kFloatScale = scene_scale / 65536.0f;
  constexpr float kIntScale = 256.0f;
  vec3 out;
  for (int i = 0; i < 3; ++i) {
    const int32_t of = static_cast<int32_t>(kIntScale * n[i]);
    int32_t bits;
    std::memcpy(&bits, &p[i], sizeof bits);
    bits += p[i] < 0 ? -of : of;
    float moved;
    std::memcpy(&moved, &bits, sizeof moved);
    out[i] = std::fabs(p[i]) < kOrigin ? p[i] + kFloatScale * n[i] : moved;
  }
  return out;
}

}  // namespace rad
