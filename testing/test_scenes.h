// Programmatic test scenes with closed-form answers (docs/references.md). Header-only.
#pragma once

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/scene/scene.h"

namespace rad::testing {

inline uint32_t AddMaterial(Scene* s, const std::string& name, vec3 kd, vec3 ke) {
  Material m;
  m.name = name;
  m.kd = kd;
  m.ke = ke;
  s->materials.push_back(m);
  return static_cast<uint32_t>(s->materials.size() - 1);
}

// A triangle, corners counter-clockwise seen from its front.
inline void AddTriangle(Scene* s, vec3 a, vec3 b, vec3 c, uint32_t mat) {
  const vec3 n = glm::normalize(glm::cross(b - a, c - a));
  for (const vec3& p : {a, b, c}) {
    s->positions.push_back(p);
    s->normals.push_back(n);
    s->uv0.emplace_back(0.0f);
  }
  s->material.push_back(mat);
}

// A triangle soup (three corners a triangle, as testing/procedural.h makes them), each
// triangle's winding reversed when `flip`.
inline void AddTriangles(Scene* s, const std::vector<vec3>& corners, uint32_t mat,
                         bool flip = false) {
  for (size_t i = 0; i + 2 < corners.size(); i += 3)
    AddTriangle(s, corners[i], corners[i + (flip ? 2 : 1)], corners[i + (flip ? 1 : 2)], mat);
}

// Quad a-b-c-d (counter-clockwise seen from its front), as two triangles.
inline void AddQuad(Scene* s, vec3 a, vec3 b, vec3 c, vec3 d, uint32_t mat) {
  AddTriangle(s, a, b, c, mat);
  AddTriangle(s, a, c, d, mat);
}

// Quad a-b-c-d oriented so that its front faces the point `toward`.
inline void AddQuadFacing(Scene* s, vec3 a, vec3 b, vec3 c, vec3 d, vec3 toward, uint32_t mat) {
  if (glm::dot(glm::cross(b - a, c - a), toward - a) < 0) {
    AddQuad(s, a, d, c, b, mat);
  } else {
    AddQuad(s, a, b, c, d, mat);
  }
}

// Where the line o + t d meets triangle a b c (either facing, edges included), in double: its t,
// or NaN where it misses it or the triangle is degenerate.
inline double RayTriangleT(const dvec3& o, const dvec3& d, const dvec3& a, const dvec3& b,
                           const dvec3& c) {
  constexpr double kMiss = std::numeric_limits<double>::quiet_NaN();
  const dvec3 e1 = b - a, e2 = c - a, pv = glm::cross(d, e2);
  const double det = glm::dot(e1, pv);
  if (std::fabs(det) < 1e-300) return kMiss;
  const dvec3 tv = o - a;
  const double u = glm::dot(tv, pv) / det;
  if (u < 0 || u > 1) return kMiss;
  const dvec3 q = glm::cross(tv, e1);
  const double v = glm::dot(d, q) / det;
  if (v < 0 || u + v > 1) return kMiss;
  return glm::dot(e2, q) / det;
}

// The closest triangle (either facing) along o + t d with t > min_t, by brute force in double
// (an oracle independent of the octree and the gather): its index, or -1; *t_hit its t.
inline int BruteForceHit(const Scene& s, const dvec3& o, const dvec3& d, double min_t,
                         double* t_hit = nullptr) {
  double best = 1e300;
  int hit = -1;
  for (size_t t = 0; t < s.TriangleCount(); ++t) {
    const double dist = RayTriangleT(o, d, dvec3(s.positions[3 * t]), dvec3(s.positions[3 * t + 1]),
                                     dvec3(s.positions[3 * t + 2]));
    if (dist > min_t && dist < best) {  // false for NaN
      best = dist;
      hit = static_cast<int>(t);
    }
  }
  if (t_hit != nullptr) *t_hit = best;
  return hit;
}

inline void Finish(Scene* s) {
  s->bounds = Aabb();
  for (const vec3& p : s->positions) s->bounds.Extend(p);
}

// The inside of the cube [0, side]^3, every face facing inwards, one material.
inline Scene FurnaceCube(float side, float albedo, float emission) {
  Scene s;
  const uint32_t m = AddMaterial(&s, "furnace", vec3(albedo), vec3(emission));
  const float a = side;
  const vec3 c(a / 2);
  AddQuadFacing(&s, {0, 0, 0}, {a, 0, 0}, {a, 0, a}, {0, 0, a}, c, m);
  AddQuadFacing(&s, {0, a, 0}, {a, a, 0}, {a, a, a}, {0, a, a}, c, m);
  AddQuadFacing(&s, {0, 0, 0}, {0, a, 0}, {0, a, a}, {0, 0, a}, c, m);
  AddQuadFacing(&s, {a, 0, 0}, {a, a, 0}, {a, a, a}, {a, 0, a}, c, m);
  AddQuadFacing(&s, {0, 0, 0}, {a, 0, 0}, {a, a, 0}, {0, a, 0}, c, m);
  AddQuadFacing(&s, {0, 0, a}, {a, 0, a}, {a, a, a}, {0, a, a}, c, m);
  Finish(&s);
  return s;
}

// Inside of a UV sphere of radius r (facets facing the centre); facets whose centre lies
// within `cap_deg` of +y emit `cap_emission`; every facet has albedo `albedo`.
inline Scene SphereInterior(int stacks, int slices, float r, float cap_deg, float albedo,
                            float cap_emission) {
  Scene s;
  const uint32_t wall = AddMaterial(&s, "wall", vec3(albedo), vec3(0.0f));
  const uint32_t cap = AddMaterial(&s, "cap", vec3(albedo), vec3(cap_emission));
  auto pt = [&](int i, int j) {
    const double th = kPi * i / stacks, ph = 2 * kPi * j / slices;
    return vec3(static_cast<float>(r * std::sin(th) * std::cos(ph)),
                static_cast<float>(r * std::cos(th)),
                static_cast<float>(r * std::sin(th) * std::sin(ph)));
  };
  for (int i = 0; i < stacks; ++i)
    for (int j = 0; j < slices; ++j) {
      const vec3 a = pt(i, j), b = pt(i + 1, j), c = pt(i + 1, j + 1), d = pt(i, j + 1);
      const double th_c = kPi * (i + 0.5) / stacks;
      const uint32_t m = th_c * 180.0 / kPi < cap_deg ? cap : wall;
      // Inward-facing: counter-clockwise seen from the centre.
      if (i != 0) AddTriangle(&s, a, b, d, m);
      if (i != stacks - 1) AddTriangle(&s, b, c, d, m);
    }
  Finish(&s);
  return s;
}

}  // namespace rad::testing
