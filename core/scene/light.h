// Punctual lights (glTF KHR_lights_punctual): point, spot and directional, in photometric
// units (docs/materials.md, "Units"): point and spot intensity in candela (cd), directional
// illuminance in lux (lm/m²), emissive radiance in cd/m². A light of intensity I at distance d
// gives a surface whose normal makes angle theta with the light the illuminance
// E = I cos(theta) / d², so its lightmap texel holds H = E / pi (cd/m²).
// Pure math, no shadows: the baker and the tracer test visibility themselves (octree shadow
// rays).
#pragma once

#include <string>
#include <vector>

#include "core/util/math.h"

namespace rad {

struct PunctualLight {
  enum class Type { kPoint, kSpot, kDirectional };
  Type type = Type::kPoint;
  std::string name;             // the glTF light's name, else "lights[i]"
  dvec3 position{0.0};          // point and spot: where the light is (scene units)
  dvec3 direction{0, 0, -1};    // spot and directional: unit, the way the light travels
  vec3 color{1.0f};             // linear RGB, each in [0, 1] by convention (not enforced)
  double intensity = 1.0;       // cd (point, spot) or lux (directional), >= 0, finite
  double range = 0;             // point and spot: > 0 limits the reach (glTF window); 0: none
  double inner_cone = 0;        // spot: radians, in [0, outer_cone)
  double outer_cone = kPi / 4;  // spot: radians, in (inner_cone, pi/2]
  const char* TypeName() const;
};

// What a light sends to a point, unshadowed.
struct LightArrival {
  dvec3 to_light{0.0};  // unit direction from the point towards the light
  // Illuminance on a plane facing the light (lux), per channel: color x intensity x (spot
  // cone) x (range window) / d² (point, spot) or color x intensity (directional). Zero outside
  // a spot's cone or beyond the range.
  dvec3 normal_illuminance{0.0};
};

LightArrival ArriveAt(const PunctualLight& light, const dvec3& p);

// The spot cone's smooth falloff of KHR_lights_punctual at cos(angle to the axis) = cd:
// t = clamp((cd - cos outer) / (cos inner - cos outer), 0, 1), then t².
double SpotFalloff(double cos_inner, double cos_outer, double cd);
// The range window glTF recommends: clamp(1 - (d / range)^4, 0, 1) (1 without a range).
double RangeWindow(double range, double d);

// H = E / pi on a surface at p with unit normal n, of every light, unshadowed (cd/m²).
dvec3 UnshadowedH(const std::vector<PunctualLight>& lights, const dvec3& p, const dvec3& n);

}  // namespace rad
