// GGX checks against docs/references.md (closed forms and tabulated values computed outside this
// code) and against numerical integration that does not use the sampling routine under test.
#include "core/trace/brdf.h"

#include <random>

#include <gtest/gtest.h>

namespace rad {
namespace {

vec3 Reflect(const vec3& wo, const vec3& h) { return 2.0f * glm::dot(wo, h) * h - wo; }

// Quadrature over microfacet normals: h(u, v) distributed as D(h) cos(theta_h) (GGX's
// closed-form inverse CDF, tan(theta_h) = alpha sqrt(u / (1 - u))), midpoint rule on a
// fine (u, v) grid: int g(h) dw_h = int int g(h) / (D cos) du dv.
template <typename G>
double IntegrateOverH(double alpha, G g, int nu = 1500, int nv = 600) {
  double sum = 0;
  for (int i = 0; i < nu; ++i) {
    const double u = (i + 0.5) / nu;
    const double th = std::atan(alpha * std::sqrt(u / (1 - u)));
    for (int j = 0; j < nv; ++j) {
      const double ph = 2 * kPi * (j + 0.5) / nv;
      const vec3 h(static_cast<float>(std::sin(th) * std::cos(ph)),
                   static_cast<float>(std::sin(th) * std::sin(ph)),
                   static_cast<float>(std::cos(th)));
      const double p = GgxD(std::cos(th), alpha) * std::cos(th);
      sum += g(h) / p;
    }
  }
  return sum / (static_cast<double>(nu) * nv);
}

// Directional albedo of the BRDF with F = 1 by quadrature (dw_i = 4 (o.h) dw_h).
double AlbedoByQuadrature(double cos_o, double alpha) {
  const vec3 wo(static_cast<float>(std::sqrt(1 - cos_o * cos_o)), 0.0f, static_cast<float>(cos_o));
  return IntegrateOverH(alpha, [&](const vec3& h) {
    const float oh = glm::dot(wo, h);
    if (oh <= 0) return 0.0;
    const vec3 wi = Reflect(wo, h);
    if (wi.z <= 0) return 0.0;
    return static_cast<double>(SpecularBrdf(wo, wi, static_cast<float>(alpha), vec3(1.0f)).x) *
           wi.z * 4 * oh;
  });
}

TEST(Ggx, DistributionIsNormalised) {
  for (double alpha : {0.05, 0.1, 0.5, 1.0}) {
    // int D(h) (n.h) dw = 2 pi int_0^1 D(mu) mu dmu, midpoint rule in mu.
    const int n = 2'000'000;
    double sum = 0;
    for (int i = 0; i < n; ++i) {
      const double mu = (i + 0.5) / n;
      sum += GgxD(mu, alpha) * mu;
    }
    EXPECT_NEAR(2 * kPi * sum / n, 1.0, 1e-4) << "alpha " << alpha;
  }
}

TEST(Ggx, MaskingIsConsistentWithDistribution) {
  // int G1(o) D(h) max(0, o.h) dw_h = n.o (docs/references.md).
  for (double alpha : {0.1, 0.5, 1.0})
    for (double c : {0.2, 0.6, 0.95}) {
      const vec3 wo(static_cast<float>(std::sqrt(1 - c * c)), 0.0f, static_cast<float>(c));
      // Plain midpoint rule in (theta_h, phi_h): the integrand is bounded here.
      const int nt = 3000, np = 1000;
      double v = 0;
      for (int i = 0; i < nt; ++i) {
        const double th = 0.5 * kPi * (i + 0.5) / nt;
        for (int j = 0; j < np; ++j) {
          const double ph = 2 * kPi * (j + 0.5) / np;
          const double oh = wo.x * std::sin(th) * std::cos(ph) + wo.z * std::cos(th);
          if (oh > 0) v += GgxD(std::cos(th), alpha) * oh * std::sin(th);
        }
      }
      v *= SmithG1(c, alpha) * (0.5 * kPi / nt) * (2 * kPi / np);
      EXPECT_NEAR(v, c, 2e-3 * c) << "alpha " << alpha << " cos " << c;
    }
}

TEST(Ggx, DirectionalAlbedoMatchesReferenceValues) {
  // docs/references.md: F = 1, normal incidence.
  EXPECT_NEAR(AlbedoByQuadrature(1.0, 1.0), 0.306853, 1e-3);
  EXPECT_NEAR(AlbedoByQuadrature(1.0, 0.5), 0.6879, 1e-3);
  EXPECT_NEAR(AlbedoByQuadrature(1.0, 0.1), 0.9883, 1e-3);
  // The table used for layering agrees with quadrature (bilinear interpolation error).
  for (double alpha : {0.1, 0.35, 0.5, 0.8, 1.0})
    for (double c : {0.1, 0.3, 0.5, 0.8, 0.98}) {
      const double q = AlbedoByQuadrature(c, alpha);
      const float t =
          SpecularAlbedo(vec3(1.0f), static_cast<float>(c), static_cast<float>(alpha)).x;
      EXPECT_NEAR(t, q, 0.01 * q + 2e-3) << "alpha " << alpha << " cos " << c;
    }
}

TEST(Ggx, CosineWeightedAverageAlbedo) {
  // E_avg = 2 int E(mu) mu dmu: 0.9721 / 0.7002 / 0.4091 for alpha 0.1 / 0.5 / 1.
  const double want[3] = {0.9721, 0.7002, 0.4091};
  const float alphas[3] = {0.1f, 0.5f, 1.0f};
  for (int k = 0; k < 3; ++k) {
    const int n = 400;
    double sum = 0;
    for (int i = 0; i < n; ++i) {
      const float mu = (i + 0.5f) / n;
      sum += SpecularAlbedo(vec3(1.0f), mu, alphas[k]).x * mu;
    }
    EXPECT_NEAR(2 * sum / n, want[k], 0.01 * want[k]) << "alpha " << alphas[k];
  }
}

TEST(Ggx, ImportanceSamplingMatchesQuadrature) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (float alpha : {0.1f, 0.3f, 0.7f})
    for (float c : {0.25f, 0.7f}) {
      const vec3 wo(std::sqrt(1 - c * c), 0.0f, c);
      // Estimator f cos / pdf with stratified visible-normal samples.
      const int n = 256;
      double est = 0;
      int inside = 0;
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          const vec3 h = SampleGgxVisibleNormal(wo, alpha, (i + u(rng)) / n, (j + u(rng)) / n);
          const vec3 wi = Reflect(wo, h);
          if (wi.z <= 0) continue;
          ++inside;
          const double pdf = SpecularPdf(wo, wi, alpha);
          ASSERT_GT(pdf, 0);
          est += SpecularBrdf(wo, wi, alpha, vec3(1.0f)).x * wi.z / pdf;
        }
      const double q = AlbedoByQuadrature(c, alpha);
      EXPECT_NEAR(est / (n * n), q, 3e-3 * q + 1e-4) << "alpha " << alpha << " cos " << c;
      // The pdf integrates (by quadrature over h) to the fraction of samples above the horizon.
      const double mass = IntegrateOverH(alpha, [&](const vec3& h) {
        const float oh = glm::dot(wo, h);
        if (oh <= 0) return 0.0;
        const vec3 wi = Reflect(wo, h);
        return wi.z <= 0 ? 0.0 : SpecularPdf(wo, wi, alpha) * 4 * oh;
      });
      EXPECT_NEAR(mass, static_cast<double>(inside) / (n * n), 3e-3) << "alpha " << alpha;
    }
}

TEST(Ggx, SampledDirectionsFollowThePdf) {
  // Histogram over cos(theta_i) bins against the pdf integrated over each bin.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const float alpha = 0.4f, c = 0.5f;
  const vec3 wo(std::sqrt(1 - c * c), 0.0f, c);
  const int bins = 8, samples = 400000;
  double hist[bins] = {};
  for (int s = 0; s < samples; ++s) {
    const vec3 wi = Reflect(wo, SampleGgxVisibleNormal(wo, alpha, u(rng), u(rng)));
    if (wi.z > 0) hist[std::min(bins - 1, static_cast<int>(wi.z * bins))] += 1.0 / samples;
  }
  const int nmu = 800, nphi = 800;
  double want[bins] = {};
  for (int i = 0; i < nmu; ++i) {
    const double mu = (i + 0.5) / nmu;
    for (int j = 0; j < nphi; ++j) {
      const double ph = 2 * kPi * (j + 0.5) / nphi;
      const double st = std::sqrt(1 - mu * mu);
      const vec3 wi(static_cast<float>(st * std::cos(ph)), static_cast<float>(st * std::sin(ph)),
                    static_cast<float>(mu));
      want[std::min(bins - 1, static_cast<int>(mu * bins))] +=
          SpecularPdf(wo, wi, alpha) * (2 * kPi) / (static_cast<double>(nmu) * nphi);
    }
  }
  for (int b = 0; b < bins; ++b) EXPECT_NEAR(hist[b], want[b], 4e-3) << "bin " << b;
}

TEST(Ggx, WhiteFurnaceNeverAboveOne) {
  // Directional albedo of the layered material: specular by quadrature + layered diffuse.
  for (float alpha : {0.05f, 0.2f, 0.5f, 1.0f})
    for (float c : {0.05f, 0.3f, 0.7f, 1.0f}) {
      const double spec_f1 = AlbedoByQuadrature(c, alpha);
      // White metal (F0 = 1): the specular lobe alone, <= 1.
      EXPECT_LE(spec_f1, 1.0 + 1e-3);
      // White dielectric: F0 = 0.04 specular + white diffuse weighted by 1 - E_spec.
      SurfaceBsdf b;
      b.specular = true;
      b.alpha = alpha;
      b.diffuse_albedo = vec3(1.0f);
      b.f0 = b.dielectric_f0 = vec3(0.04f);
      const vec3 wo(std::sqrt(1 - c * c), 0.0f, c);
      const double spec = IntegrateOverH(
          alpha,
          [&](const vec3& h) {
            const float oh = glm::dot(wo, h);
            if (oh <= 0) return 0.0;
            const vec3 wi = Reflect(wo, h);
            if (wi.z <= 0) return 0.0;
            return static_cast<double>(SpecularBrdf(wo, wi, alpha, b.f0).x) * wi.z * 4 * oh;
          },
          600, 300);
      const double total = spec + b.LayeredDiffuse(c).x;
      EXPECT_LE(total, 1.0 + 5e-3) << "alpha " << alpha << " cos " << c;
      EXPECT_GE(total, 0.97) << "alpha " << alpha << " cos " << c;  // layering loses little
    }
}

TEST(Ggx, NoNanAtGrazingAndDegenerateInputs) {
  const vec3 grazing(1.0f, 0.0f, 0.0f);
  for (float alpha : {kDeltaAlpha, 0.01f, 0.5f, 1.0f}) {
    const vec3 h =
        SampleGgxVisibleNormal(glm::normalize(vec3(1.0f, 0.0f, 1e-8f)), alpha, 0.999f, 0.5f);
    EXPECT_TRUE(IsFinite(h));
    EXPECT_TRUE(IsFinite(SpecularBrdf(grazing, grazing, alpha, vec3(0.5f))));
    EXPECT_EQ(SpecularPdf(grazing, vec3(0, 0, 1), alpha), 0.0);
    EXPECT_TRUE(IsFinite(SpecularBrdf(vec3(0, 0, 1), vec3(0, 0, 1), alpha, vec3(0.5f))));
    EXPECT_TRUE(IsFinite(SpecularAlbedo(vec3(0.5f), 0.0f, alpha)));
  }
}

}  // namespace
}  // namespace rad
