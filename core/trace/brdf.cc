#include "core/trace/brdf.h"

#include <array>
#include <cmath>

namespace rad {

double GgxD(double nh, double alpha) {
  if (nh <= 0) return 0;
  const double a2 = alpha * alpha;
  const double d = nh * nh * (a2 - 1) + 1;
  return a2 / (kPi * d * d);
}

double GgxLambda(double c, double alpha) {
  if (c >= 1) return 0;
  if (c <= 0) return 1e30;
  const double tan2 = (1 - c * c) / (c * c);
  return 0.5 * (-1 + std::sqrt(1 + alpha * alpha * tan2));
}

double SmithG1(double c, double alpha) { return 1 / (1 + GgxLambda(c, alpha)); }

double SmithG2(double co, double ci, double alpha) {
  return 1 / (1 + GgxLambda(co, alpha) + GgxLambda(ci, alpha));
}

vec3 Schlick(const vec3& f0, float cos_theta) {
  const float c = std::clamp(cos_theta, 0.0f, 1.0f);
  const float m = 1 - c, m2 = m * m;
  return f0 + (vec3(1.0f) - f0) * (m2 * m2 * m);
}

vec3 SpecularBrdf(const vec3& wo, const vec3& wi, float alpha, const vec3& f0) {
  if (wo.z <= 0 || wi.z <= 0) return vec3(0.0f);
  vec3 h = wo + wi;
  const float len = glm::length(h);
  if (!(len > 1e-12f)) return vec3(0.0f);
  h /= len;
  const double d = GgxD(h.z, alpha);
  const double g = SmithG2(wo.z, wi.z, alpha);
  const double s = d * g / (4.0 * wo.z * wi.z);
  if (!std::isfinite(s)) return vec3(0.0f);
  return static_cast<float>(s) * Schlick(f0, glm::dot(wo, h));
}

vec3 SampleGgxVisibleNormal(const vec3& wo, float alpha, float u1, float u2) {
  // Heitz 2018, "Sampling the GGX Distribution of Visible Normals" (isotropic case).
  const vec3 vh = glm::normalize(vec3(alpha * wo.x, alpha * wo.y, wo.z));
  const float lensq = vh.x * vh.x + vh.y * vh.y;
  const vec3 t1 = lensq > 1e-14f ? vec3(-vh.y, vh.x, 0.0f) / std::sqrt(lensq) : vec3(1, 0, 0);
  const vec3 t2 = glm::cross(vh, t1);
  const float r = std::sqrt(u1);
  const float phi = static_cast<float>(2 * kPi) * u2;
  const float p1 = r * std::cos(phi);
  float p2 = r * std::sin(phi);
  const float s = 0.5f * (1.0f + vh.z);
  p2 = (1.0f - s) * std::sqrt(std::max(0.0f, 1.0f - p1 * p1)) + s * p2;
  const vec3 nh = p1 * t1 + p2 * t2 + std::sqrt(std::max(0.0f, 1.0f - p1 * p1 - p2 * p2)) * vh;
  return glm::normalize(vec3(alpha * nh.x, alpha * nh.y, std::max(1e-7f, nh.z)));
}

double SpecularPdf(const vec3& wo, const vec3& wi, float alpha) {
  if (wo.z <= 0 || wi.z <= 0) return 0;
  vec3 h = wo + wi;
  const float len = glm::length(h);
  if (!(len > 1e-12f)) return 0;
  h /= len;
  return GgxD(h.z, alpha) * SmithG1(wo.z, alpha) / (4.0 * wo.z);
}

namespace {

constexpr int kTable = 32;
constexpr int kStrata = 64;

struct AlbedoTable {
  // [alpha][cos] -> (A, B)
  std::array<std::array<std::array<float, 2>, kTable>, kTable> ab;
  static float Cos(int i) { return (i + 0.5f) / kTable; }
  static float Alpha(int j) { return kDeltaAlpha + (1.0f - kDeltaAlpha) * j / (kTable - 1); }

  AlbedoTable() {
    for (int j = 0; j < kTable; ++j) {
      const float alpha = Alpha(j);
      for (int i = 0; i < kTable; ++i) {
        const float c = Cos(i);
        const vec3 wo(std::sqrt(1 - c * c), 0.0f, c);
        double a = 0, b = 0;
        for (int sy = 0; sy < kStrata; ++sy)
          for (int sx = 0; sx < kStrata; ++sx) {
            const vec3 h =
                SampleGgxVisibleNormal(wo, alpha, (sx + 0.5f) / kStrata, (sy + 0.5f) / kStrata);
            const float oh = glm::dot(wo, h);
            const vec3 wi = 2.0f * oh * h - wo;
            if (wi.z <= 0 || oh <= 0) continue;
            // VNDF sampling: f cos / pdf = G2 / G1(o) (F = 1).
            const double w = SmithG2(wo.z, wi.z, alpha) / SmithG1(wo.z, alpha);
            const double m = 1 - oh, s = m * m * m * m * m;
            a += (1 - s) * w;
            b += s * w;
          }
        ab[j][i] = {static_cast<float>(a / (kStrata * kStrata)),
                    static_cast<float>(b / (kStrata * kStrata))};
      }
    }
  }
};

const AlbedoTable& Table() {
  static const AlbedoTable table;  // thread-safe initialisation
  return table;
}

}  // namespace

vec3 SpecularAlbedo(const vec3& f0, float cos_o, float alpha) {
  const float c = std::clamp(cos_o, 0.0f, 1.0f);
  if (alpha < kDeltaAlpha) {
    const float m = 1 - c, s = m * m * m * m * m;
    return f0 * (1 - s) + vec3(s);
  }
  const AlbedoTable& t = Table();
  const float x = std::clamp(c * kTable - 0.5f, 0.0f, kTable - 1.0f);
  const float y =
      std::clamp((alpha - kDeltaAlpha) / (1 - kDeltaAlpha) * (kTable - 1), 0.0f, kTable - 1.0f);
  const int x0 = std::min(static_cast<int>(x), kTable - 2),
            y0 = std::min(static_cast<int>(y), kTable - 2);
  const float fx = x - x0, fy = y - y0;
  float v[2];
  for (int k = 0; k < 2; ++k)
    v[k] = (1 - fy) * ((1 - fx) * t.ab[y0][x0][k] + fx * t.ab[y0][x0 + 1][k]) +
           fy * ((1 - fx) * t.ab[y0 + 1][x0][k] + fx * t.ab[y0 + 1][x0 + 1][k]);
  return f0 * v[0] + vec3(v[1]);
}

vec3 SurfaceBsdf::LayeredDiffuse(float cos_o) const {
  if (!specular) return diffuse_albedo;
  // Under the dielectric layer (the metallic part has no diffuse layer: it is already out
  // of diffuse_albedo) the diffuse term gets what the dielectric lobe does not reflect.
  return diffuse_albedo *
         glm::max(vec3(0.0f), vec3(1.0f) - SpecularAlbedo(dielectric_f0, cos_o, alpha));
}

}  // namespace rad
