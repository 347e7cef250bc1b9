// Microfacet specular (Cook-Torrance with the GGX / Trowbridge-Reitz distribution,
// height-correlated Smith masking-shadowing, Schlick's Fresnel) and its layering over the
// lightmapped diffuse term. Formulas and checks: docs/tracer.md, docs/references.md.
//
// Frames: directions in the local shading frame have z along the normal; `cos` arguments
// are z components. alpha = perceptual roughness^2 (glTF). Below kDeltaAlpha the lobe is
// treated as a perfect mirror (a delta: one reflected ray, weight F).
#pragma once

#include "core/util/math.h"

namespace rad {

constexpr float kDeltaAlpha = 1e-3f;

// GGX normal distribution D(h) for cos(theta_h) = nh.
double GgxD(double nh, double alpha);
// Smith Lambda for a direction at cos(theta) = c (> 0).
double GgxLambda(double c, double alpha);
double SmithG1(double c, double alpha);
// Height-correlated masking-shadowing: 1 / (1 + Lambda(o) + Lambda(i)).
double SmithG2(double co, double ci, double alpha);
// Schlick's Fresnel: F0 + (1 - F0)(1 - cos)^5, cos clamped to [0, 1].
vec3 Schlick(const vec3& f0, float cos_theta);

// Cook-Torrance specular BRDF value D G2 F / (4 |n.o| |n.i|) (local frame, both z > 0).
vec3 SpecularBrdf(const vec3& wo, const vec3& wi, float alpha, const vec3& f0);

// Samples a microfacet normal from the distribution of normals visible from wo
// (Heitz 2018), u in [0, 1)^2. wo.z > 0. The reflected direction's pdf is
// SpecularPdf(wo, wi) = D(h) G1(wo) / (4 wo.z).
vec3 SampleGgxVisibleNormal(const vec3& wo, float alpha, float u1, float u2);
double SpecularPdf(const vec3& wo, const vec3& wi, float alpha);

// Directional albedo of the specular lobe with Schlick's Fresnel: F0 * A + B, where
// A = int (1 - s) f cos, B = int s f cos, s = (1 - o.h)^5, f the BRDF with F = 1.
// Tabulated once (32 x 32 over cos and alpha, 4096 stratified VNDF samples per entry) and
// interpolated bilinearly. Exact for the delta lobe (alpha < kDeltaAlpha): A = 1 - s(cos),
// B = s(cos).
vec3 SpecularAlbedo(const vec3& f0, float cos_o, float alpha);

// What a surface point reflects, from its material at that point.
struct SurfaceBsdf {
  vec3 diffuse_albedo{0.0f};  // Lambertian part before layering: (1 - metallic) * base colour
  vec3 f0{0.0f};              // specular F0 = mix(dielectric_f0, base colour, metallic)
  vec3 dielectric_f0{0.0f};   // the dielectric layer's F0 (Ks, or 0.04)
  float alpha = 1.0f;
  bool specular = false;  // false: pure Lambertian (no Ks, not metallic)

  bool Delta() const { return specular && alpha < kDeltaAlpha; }
  // Diffuse albedo after layering: what the lightmap's H is multiplied by. Energy the
  // specular lobe reflects towards wo's direction is taken from the diffuse layer, so
  // specular + diffuse albedo <= 1 for every direction (white furnace).
  vec3 LayeredDiffuse(float cos_o) const;
};

}  // namespace rad
