#include "testing/procedural.h"

#include <array>
#include <cmath>
#include <map>
#include <random>

namespace rad {

std::vector<vec3> Icosphere(int subdivisions, float radius, vec3 centre) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<glm::dvec3> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                               {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                               {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p = glm::normalize(p);
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back(glm::normalize(v[a] + v[b]));
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<std::array<int, 3>> g;
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                c = midpoint(tri[2], tri[0]);
      g.push_back({tri[0], a, c});
      g.push_back({tri[1], b, a});
      g.push_back({tri[2], c, b});
      g.push_back({a, b, c});
    }
    f.swap(g);
  }
  std::vector<vec3> out;
  out.reserve(f.size() * 3);
  for (const auto& tri : f)
    for (int i : tri) out.push_back(centre + radius * vec3(v[i]));
  return out;
}

int BumpySphereRows(int64_t triangles) {
  // rows * cols * 2 ~= triangles with cols = 2 rows (poles as degenerate-free fans).
  return std::max(4, static_cast<int>(std::sqrt(static_cast<double>(triangles) / 4.0)));
}

vec3 BumpySpherePoint(int rows, int i, int j, float radius, vec3 centre) {
  const int cols = 2 * rows;
  const double th = kPi * i / rows, ph = 2 * kPi * (j % cols) / cols;
  const glm::dvec3 d(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph));
  const double bump = 1.0 + 0.08 * std::sin(7 * th) * std::cos(5 * ph) +
                      0.03 * std::sin(23 * th + 1.0) * std::sin(19 * ph);
  if (i == 0 || i == rows) return centre + radius * vec3(0.0f, i == 0 ? 1.0f : -1.0f, 0.0f);
  return centre + radius * vec3(bump * d);
}

std::vector<vec3> BumpySphere(int64_t triangles, float radius, vec3 centre) {
  const int rows = BumpySphereRows(triangles);
  const int cols = 2 * rows;
  auto point = [&](int i, int j) { return BumpySpherePoint(rows, i, j, radius, centre); };
  std::vector<vec3> out;
  out.reserve(static_cast<size_t>(rows) * cols * 6);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) {
      const vec3 a = point(i, j), b = point(i + 1, j), c = point(i + 1, j + 1), d = point(i, j + 1);
      // Outward counter-clockwise: (a, d, c) and (a, c, b) seen from outside.
      if (i != 0) out.insert(out.end(), {a, d, b});
      if (i != rows - 1) out.insert(out.end(), {d, c, b});
    }
  return out;
}

std::vector<vec3> RandomTriangles(int64_t count, float size, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f), s(-0.5f, 0.5f);
  std::vector<vec3> out;
  out.reserve(static_cast<size_t>(count) * 3);
  while (static_cast<int64_t>(out.size()) < 3 * count) {
    const vec3 a(u(rng), u(rng), u(rng));
    const vec3 b = a + size * vec3(s(rng), s(rng), s(rng));
    const vec3 c = a + size * vec3(s(rng), s(rng), s(rng));
    if (glm::length(glm::cross(b - a, c - a)) < 1e-6f * size * size) continue;
    out.insert(out.end(), {a, b, c});
  }
  return out;
}

}  // namespace rad
