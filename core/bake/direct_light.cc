#include "core/bake/direct_light.h"

#include <cmath>

namespace rad {

AnalyticDirectLight::AnalyticDirectLight(const Scene& scene, int max_emitters) {
  const size_t ntri = scene.TriangleCount();
  for (size_t t = 0; t < ntri; ++t) {
    const Material& m = scene.materials[scene.material[t]];
    if (!m.Emissive()) continue;
    emitters_.push_back({{dvec3(scene.positions[3 * t]), dvec3(scene.positions[3 * t + 1]),
                          dvec3(scene.positions[3 * t + 2])},
                         m.ke,
                         scene.material[t]});
  }
  enabled_ = static_cast<int>(emitters_.size()) <= max_emitters;
}

bool AnalyticDirectLight::Evaluate(const std::vector<GatherPoint>& points, PunctualDirect* lights,
                                   std::vector<vec3>* out) const {
  // Cost: points x emitter triangles clipped polygons; skipped where that is too much work.
  const bool emitters = enabled_ && !emitters_.empty() &&
                        static_cast<double>(points.size()) * emitters_.size() <= 2e9;
  if (!emitters && lights == nullptr) return false;
  out->assign(points.size(), vec3(0.0f));
  if (emitters)
    for (size_t i = 0; i < points.size(); ++i) (*out)[i] = At(points[i]);
  if (lights != nullptr) lights->Add(points, out);
  return true;
}

double AnalyticDirectLight::FormFactor(const Emitter& e, const dvec3& p, const dvec3& n) {
  const dvec3 en = glm::cross(e.v[1] - e.v[0], e.v[2] - e.v[0]);
  if (glm::dot(en, p - e.v[0]) <= 0) return 0;  // behind the emitter: one-sided
  dvec3 poly[4];
  int m = 0;
  for (int k = 0; k < 3; ++k) {
    const dvec3 a = e.v[k] - p, b = e.v[(k + 1) % 3] - p;
    const double da = glm::dot(a, n), db = glm::dot(b, n);
    if (da >= 0) poly[m++] = a;
    if ((da >= 0) != (db >= 0)) poly[m++] = a + (b - a) * (da / (da - db));
  }
  double f = 0;
  for (int k = 0; k < m; ++k) {
    const dvec3 a = poly[k], b = poly[(k + 1) % m];
    const dvec3 c = glm::cross(a, b);
    const double len = glm::length(c);
    if (len <= 0) continue;
    f += std::atan2(len, glm::dot(a, b)) * glm::dot(n, c) / len;
  }
  return std::fabs(f) / (2 * kPi);
}

vec3 AnalyticDirectLight::At(const GatherPoint& gp) const {
  const dvec3 p(gp.position), n(gp.normal);
  dvec3 sum(0.0);
  for (const Emitter& e : emitters_) sum += dvec3(e.ke) * FormFactor(e, p, n);
  return vec3(sum);
}

void AnalyticDirectLight::FormFactors(const GatherPoint& gp, std::vector<double>* out) const {
  const dvec3 p(gp.position), n(gp.normal);
  out->resize(emitters_.size());
  for (size_t i = 0; i < emitters_.size(); ++i) (*out)[i] = FormFactor(emitters_[i], p, n);
}

}  // namespace rad
