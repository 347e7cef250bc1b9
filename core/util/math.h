// Small geometry helpers over GLM. Double precision where it matters (form factors, weights);
// float for bulk data that the GPU reads.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/glm.hpp>

namespace rad {

using glm::dvec3;
using glm::vec2;
using glm::vec3;
using glm::vec4;

constexpr double kPi = 3.14159265358979323846;

struct Aabb {
  vec3 lo{std::numeric_limits<float>::max()};
  vec3 hi{-std::numeric_limits<float>::max()};
  void Extend(const vec3& p) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  void Extend(const Aabb& b) {
    lo = glm::min(lo, b.lo);
    hi = glm::max(hi, b.hi);
  }
  bool Empty() const { return lo.x > hi.x; }
  vec3 Center() const { return 0.5f * (lo + hi); }
  float Diagonal() const { return Empty() ? 0.0f : glm::length(hi - lo); }
};

// Orthonormal basis around a unit normal (Duff et al. 2017, branchless, no singularity).
inline void OrthonormalBasis(const vec3& n, vec3* t, vec3* b) {
  const float sign = std::copysign(1.0f, n.z);
  const float a = -1.0f / (sign + n.z);
  const float bb = n.x * n.y * a;
  *t = vec3(1.0f + sign * n.x * n.x * a, sign * bb, -sign * n.x);
  *b = vec3(bb, sign + n.y * n.y * a, -n.y);
}

inline bool IsFinite(const vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

inline float Luminance(const vec3& c) { return 0.2126f * c.r + 0.7152f * c.g + 0.0722f * c.b; }

}  // namespace rad
