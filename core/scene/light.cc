#include "core/scene/light.h"

#include <algorithm>
#include <cmath>

namespace rad {

const char* PunctualLight::TypeName() const {
  switch (type) {
    case Type::kPoint:
      return "point";
    case Type::kSpot:
      return "spot";
    case Type::kDirectional:
      return "directional";
  }
  return "?";
}

double SpotFalloff(double cos_inner, double cos_outer, double cd) {
  // The extension's lightAngleScale guards a zero-width transition with max(0.001, ...).
  const double scale = 1.0 / std::max(0.001, cos_inner - cos_outer);
  const double t = std::clamp((cd - cos_outer) * scale, 0.0, 1.0);
  return t * t;
}

double RangeWindow(double range, double d) {
  if (!(range > 0)) return 1.0;
  const double r = d / range, r2 = r * r;
  return std::clamp(1.0 - r2 * r2, 0.0, 1.0);
}

LightArrival ArriveAt(const PunctualLight& light, const dvec3& p) {
  LightArrival a;
  const dvec3 color(light.color);
  if (light.type == PunctualLight::Type::kDirectional) {
    a.to_light = -light.direction;
    a.normal_illuminance = color * light.intensity;
    return a;
  }
  const dvec3 d = light.position - p;
  const double d2 = glm::dot(d, d);
  if (!(d2 > 0)) return a;  // at the light itself: nothing defined, nothing sent
  const double distance = std::sqrt(d2);
  a.to_light = d / distance;
  double k = light.intensity * RangeWindow(light.range, distance) / d2;
  if (light.type == PunctualLight::Type::kSpot)
    k *= SpotFalloff(std::cos(light.inner_cone), std::cos(light.outer_cone),
                     glm::dot(light.direction, -a.to_light));
  a.normal_illuminance = color * k;
  return a;
}

dvec3 UnshadowedH(const std::vector<PunctualLight>& lights, const dvec3& p, const dvec3& n) {
  dvec3 h(0.0);
  for (const PunctualLight& l : lights) {
    const LightArrival a = ArriveAt(l, p);
    const double c = glm::dot(n, a.to_light);
    if (c > 0) h += a.normal_illuminance * (c / kPi);
  }
  return h;
}

}  // namespace rad
