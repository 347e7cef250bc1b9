#include "core/scene/default_view.h"

namespace rad {

DefaultView ChooseDefaultView(const Scene& scene) {
  DefaultView v;
  if (scene.TriangleCount() == 0 || scene.bounds.Empty()) return v;
  const dvec3 centre(scene.bounds.Center());
  dvec3 sum_an(0.0);
  double total = 0, outward = 0;
  for (size_t t = 0; t < scene.TriangleCount(); ++t) {
    const double a = scene.Area(t);
    const dvec3 n(scene.GeometricNormal(t));
    const dvec3 c = (dvec3(scene.positions[3 * t]) + dvec3(scene.positions[3 * t + 1]) +
                     dvec3(scene.positions[3 * t + 2])) /
                    3.0;
    sum_an += a * n;
    total += a;
    outward += a * glm::dot(c - centre, n);
  }
  // Preference order on ties: the former default (from -z) first.
  const dvec3 dirs[6] = {{0, 0, 1}, {0, 0, -1}, {1, 0, 0}, {-1, 0, 0}, {0, -1, 0}, {0, 1, 0}};
  int best = 0;
  double best_score = -glm::dot(sum_an, dirs[0]);
  for (int i = 1; i < 6; ++i) {
    const double s = -glm::dot(sum_an, dirs[i]);
    if (s > best_score + 1e-9 * total) best = i, best_score = s;
  }
  if (best_score > 1e-3 * total) {
    v.direction = dirs[best];
  } else if (outward < 0) {
    v.inside = true;  // closed, faces inwards: a room
  }
  if (std::abs(v.direction.y) > 0.5) v.up = dvec3(0, 0, v.direction.y < 0 ? -1 : 1);
  return v;
}

}  // namespace rad
