// The hemicube's geometry against the closed forms of docs/references.md ("Hemicube facts").
#include "core/bake/hemicube.h"

#include <gtest/gtest.h>

#include "core/scene/scene_loader.h"

namespace rad {
namespace {

TEST(Hemicube, DeltaFormFactorsSumToOnePlusTheKnownExcess) {
  // Sum of the unnormalised delta form factors: 1 + 0.542/N^2 (references), so the map must
  // be normalised; the stored floats then sum to 1 within float rounding.
  for (int n : {16, 32, 64, 128, 256}) {
    const HemicubeWeights w = MakeHemicubeWeights(n);
    EXPECT_EQ(w.width, 3 * n);
    EXPECT_EQ(w.height, n);
    EXPECT_NEAR((w.raw_sum - 1.0) * n * n, 0.542, 0.01) << "N=" << n;
    EXPECT_NEAR(w.float_sum, 1.0, 1e-6) << "N=" << n;
  }
}

TEST(Hemicube, WeightsMatchTheLambertDensity) {
  // Top face centre pixel: dA / (pi (x^2 + y^2 + 1)^2) with x, y ~ 0; a side face pixel at
  // height z: z dA / (pi (x^2 + z^2 + 1)^2). Normalisation changes them by 1/raw_sum only.
  const int n = 64;
  const HemicubeWeights w = MakeHemicubeWeights(n);
  const double da = (2.0 / n) * (2.0 / n);
  const int i = n / 2, j = n / 2;
  const double x = (i + 0.5) * 2.0 / n - 1.0, y = (j + 0.5) * 2.0 / n - 1.0;
  EXPECT_NEAR(w.weights[j * w.width + i] * w.raw_sum, da / (kPi * std::pow(x * x + y * y + 1, 2)),
              1e-9);
  const int si = 10, sj = 5;  // first side block: x0 = n, y0 = 0
  const double u = (si + 0.5) * 2.0 / n - 1.0, v = (sj + 0.5) * 2.0 / n;
  EXPECT_NEAR(w.weights[sj * w.width + n + si] * w.raw_sum,
              v * da / (kPi * std::pow(u * u + v * v + 1, 2)), 1e-9);
  // The front face is a square of half-side 1 at distance 1 over the sample point: four
  // corner cases of Howell B-3 with X = Y = 1, F = 4 x 0.1385316.
  double front = 0;
  for (int jj = 0; jj < n; ++jj)
    for (int ii = 0; ii < n; ++ii) front += w.weights[jj * w.width + ii];
  EXPECT_NEAR(front * w.raw_sum, 4 * 0.1385316, 5e-4);
}

TEST(Hemicube, FacesAreRightHandedAndCoverTheHemisphere) {
  for (const vec3 nrm : {vec3(0, 0, 1), vec3(0, -1, 0), glm::normalize(vec3(1, 2, -3))}) {
    const auto faces = HemicubeFaces(nrm);
    EXPECT_NEAR(glm::dot(faces[0].forward, nrm), 1.0f, 1e-6f);
    EXPECT_FALSE(faces[0].half);
    for (const HemicubeFace& f : faces) {
      EXPECT_NEAR(glm::length(glm::cross(f.right, f.up) + f.forward), 0.0f, 1e-5f);
      EXPECT_NEAR(glm::dot(f.right, f.up), 0.0f, 1e-6f);
    }
    for (int k = 1; k < 5; ++k) {
      EXPECT_TRUE(faces[k].half);
      EXPECT_NEAR(glm::dot(faces[k].forward, nrm), 0.0f, 1e-6f);  // sideways
      EXPECT_NEAR(glm::dot(faces[k].up, nrm), 1.0f, 1e-6f);       // half towards the normal
    }
  }
}

TEST(Hemicube, ProjectionMapsTheFaceCornersToTheViewport) {
  const float near = 1e-3f;
  const auto faces = HemicubeFaces(vec3(0, 0, 1));
  for (const HemicubeFace& f : faces) {
    const glm::mat4 m = FaceProjection(f, near);
    const float y0 = f.half ? 0.0f : -1.0f;
    for (float sx : {-1.0f, 1.0f})
      for (float sy : {y0, 1.0f}) {
        const vec3 dir = f.forward + sx * f.right + sy * f.up;  // a corner of the face at d = 1
        const glm::vec4 c = m * glm::vec4(dir * 5.0f, 1.0f);
        EXPECT_NEAR(c.x / c.w, sx, 1e-5f);
        EXPECT_NEAR(c.y / c.w, sy == y0 ? -1.0f : 1.0f, 1e-5f);
        const float depth = c.z / c.w;  // reversed Z: near plane at 1, infinity at 0
        EXPECT_GT(depth, 0.0f);
        EXPECT_LT(depth, 1.0f);
      }
  }
}

TEST(Hemicube, CullingKeepsWhatAFaceSeesAndDropsWhatIsBehind) {
  const auto faces = HemicubeFaces(vec3(0, 0, 1));
  const vec3 eye(0.0f);
  const float near = 1e-4f;
  Aabb ahead, behind, straddling;
  ahead.Extend(vec3(-0.1f, -0.1f, 1.0f));
  ahead.Extend(vec3(0.1f, 0.1f, 1.2f));
  behind.Extend(vec3(-1, -1, -2));
  behind.Extend(vec3(1, 1, -1));
  straddling.Extend(vec3(-5, -5, -5));
  straddling.Extend(vec3(5, 5, 5));
  EXPECT_TRUE(FaceSeesBox(ahead, eye, faces[0], near));
  EXPECT_TRUE(FaceSeesBox(straddling, eye, faces[0], near));
  for (const HemicubeFace& f : faces) {
    EXPECT_FALSE(FaceSeesBox(behind, eye, f, near));  // below the surface
    EXPECT_TRUE(FaceSeesBox(straddling, eye, f, near));
  }
  for (int k = 1; k < 5; ++k)
    EXPECT_FALSE(FaceSeesBox(ahead, eye, faces[k], near) &&
                 FaceSeesBox(behind, eye, faces[k], near));
}

TEST(Hemicube, ChunksCoverEveryTriangleOnceInMortonOrder) {
  auto loaded = LoadScene(std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.obj");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const Scene& s = *loaded;  // 32 triangles
  const TriangleChunks c = BuildTriangleChunks(s, 4);
  ASSERT_EQ(c.order.size(), s.TriangleCount());
  std::vector<int> seen(s.TriangleCount(), 0);
  for (uint32_t t : c.order) ++seen[t];
  for (int k : seen) EXPECT_EQ(k, 1);
  int covered = 0;
  for (const TriangleChunks::Range& ch : c.chunks) {
    EXPECT_EQ(ch.first, covered);
    covered += ch.count;
    for (int i = ch.first; i < ch.first + ch.count; ++i)
      for (int k = 0; k < 3; ++k) {
        const vec3& p = s.positions[3 * c.order[i] + k];
        EXPECT_TRUE(p.x >= ch.box.lo.x && p.x <= ch.box.hi.x && p.y >= ch.box.lo.y &&
                    p.y <= ch.box.hi.y && p.z >= ch.box.lo.z && p.z <= ch.box.hi.z);
      }
  }
  EXPECT_EQ(covered, static_cast<int>(s.TriangleCount()));
  EXPECT_EQ(MortonCode(1, 0, 0), 1u);
  EXPECT_EQ(MortonCode(0, 1, 0), 2u);
  EXPECT_EQ(MortonCode(0, 0, 1), 4u);
  EXPECT_EQ(MortonCode(1023, 1023, 1023), (1u << 30) - 1);
}

}  // namespace
}  // namespace rad
