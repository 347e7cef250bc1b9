#include "core/bake/probes.h"

#include "absl/strings/str_cat.h"

namespace rad {

dvec3 ClosestPointOnTriangle(const dvec3& p, const dvec3& a, const dvec3& b, const dvec3& c,
                             double* b1, double* b2) {
  const dvec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) {
    *b1 = 0;
    *b2 = 0;
    return a;
  }
  const dvec3 bp = p - b;
  const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) {
    *b1 = 1;
    *b2 = 0;
    return b;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    *b1 = v;
    *b2 = 0;
    return a + v * ab;
  }
  const dvec3 cp = p - c;
  const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) {
    *b1 = 0;
    *b2 = 1;
    return c;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    *b1 = 0;
    *b2 = w;
    return a + w * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    *b1 = 1 - w;
    *b2 = w;
    return b + w * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  *b1 = v;
  *b2 = w;
  return a + ab * v + ac * w;
}

ProbeResult EvaluateProbe(const Scene& scene, const Atlas& atlas, const Lightmap& lm,
                          const ProbeSpec& probe, double max_distance) {
  ProbeResult r;
  r.spec = probe;
  double best = max_distance;
  bool found = false;
  double bb1 = 0, bb2 = 0;
  for (size_t t = 0; t < scene.TriangleCount(); ++t) {
    const vec3 n = scene.GeometricNormal(t);
    if (glm::dot(dvec3(n), probe.normal) <= 0.5) continue;
    double b1, b2;
    const dvec3 q = ClosestPointOnTriangle(probe.position, dvec3(scene.positions[3 * t]),
                                           dvec3(scene.positions[3 * t + 1]),
                                           dvec3(scene.positions[3 * t + 2]), &b1, &b2);
    const double dist = glm::length(q - probe.position);
    if (dist <= best) {
      best = dist;
      found = true;
      r.triangle = static_cast<uint32_t>(t);
      r.surface_point = vec3(q);
      r.surface_normal = n;
      bb1 = b1;
      bb2 = b2;
    }
  }
  if (!found) {
    r.error =
        absl::StrCat("no surface facing the probe's normal within ", max_distance, " world units");
    return r;
  }
  const size_t t = r.triangle;
  const vec2 uv = static_cast<float>(1 - bb1 - bb2) * atlas.uv1[3 * t] +
                  static_cast<float>(bb1) * atlas.uv1[3 * t + 1] +
                  static_cast<float>(bb2) * atlas.uv1[3 * t + 2];
  const vec3 h = lm.Sample(static_cast<int>(atlas.triangle_page[t]), uv);
  const Material& m = scene.materials[scene.material[t]];
  r.radiance = m.ke + scene.Albedo(t, static_cast<float>(bb1), static_cast<float>(bb2)) * h;
  r.irradiance = static_cast<float>(kPi) * h;
  return r;
}

}  // namespace rad
