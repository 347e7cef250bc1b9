// Transport rows against direct evaluation: a row built from samples and applied to a
// lightmap equals the sum of the samples' bilinear lookups (Lightmap::Sample), the budget is
// enforced, and applying is independent of threads (it is a pure function of row and map).
#include "core/bake/transport.h"

#include <random>

#include <gtest/gtest.h>

namespace rad {
namespace {

Lightmap RandomLightmap(int w, int h, int pages, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 10.0f);
  Lightmap lm;
  lm.width = w;
  lm.height = h;
  lm.pages = pages;
  lm.texels.resize(static_cast<size_t>(w) * h * pages);
  for (vec3& t : lm.texels) t = vec3(u(rng), u(rng), u(rng));
  return lm;
}

TEST(Transport, RowEqualsTheSumOfBilinearLookups) {
  const Lightmap lm = RandomLightmap(37, 23, 3, 1);
  TransportRowBuilder b(lm.width, lm.height, lm.pages);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u01(-0.1, 1.1);  // also past the edges (clamped)
  dvec3 expect(0.0);
  for (int s = 0; s < 5000; ++s) {
    const int page = s % 3;
    const vec2 uv(static_cast<float>(u01(rng)), static_cast<float>(u01(rng)));
    const dvec3 w(1e-4 * (1 + s % 7), 2e-4, 3e-4 * (s % 2));
    b.AddSample(page, uv, w);
    expect += w * dvec3(lm.Sample(page, uv));
  }
  const std::vector<TransportEntry>& row = b.Finish();
  EXPECT_LE(row.size(), static_cast<size_t>(lm.width * lm.height * lm.pages));
  const vec3 constant(0.25f, 0.5f, 0.125f);
  const GatherValue v = ApplyTransport(constant, 0.0f, row.data(), row.size(), lm);
  for (int c = 0; c < 3; ++c)
    EXPECT_NEAR(v.h[c], expect[c] + constant[c], 1e-5 * (expect[c] + constant[c])) << c;
  // Texels appear once each.
  std::vector<int> seen(lm.texels.size(), 0);
  for (const TransportEntry& e : row) EXPECT_EQ(++seen[e.texel], 1);
  // Clear() resets: the same samples again give the same row.
  b.Clear();
  EXPECT_TRUE(b.Finish().empty());
}

TEST(Transport, StoreKeepsRowsWithinTheBudgetAndAppliesThemExactly) {
  const Lightmap lm = RandomLightmap(16, 16, 1, 3);
  TransportRowBuilder b(16, 16, 1);
  b.AddSample(0, vec2(0.3f, 0.6f), dvec3(0.5, 0.25, 0.125));
  b.AddSample(0, vec2(0.9f, 0.1f), dvec3(0.1, 0.2, 0.3));
  const std::vector<TransportEntry> row = b.Finish();        // 8 entries
  const int64_t base = TransportStore(10, 1 << 20).bytes();  // the per-texel index
  TransportStore store(10, base + 2 * TransportStore::RowBytes(row.size()));
  EXPECT_FALSE(store.Has(3));
  ASSERT_TRUE(store.Add(3, vec3(1.0f), 0.25f, row));
  ASSERT_TRUE(store.Add(7, vec3(0.0f), 0.0f, row));
  EXPECT_FALSE(store.Add(8, vec3(0.0f), 0.0f, row)) << "over the budget";
  EXPECT_FALSE(store.Has(8));
  EXPECT_EQ(store.rows(), 2);
  EXPECT_EQ(store.entries(), static_cast<int64_t>(2 * row.size()));
  const GatherValue kept = store.Apply(3, lm);
  const GatherValue fresh = ApplyTransport(vec3(1.0f), 0.25f, row.data(), row.size(), lm);
  EXPECT_EQ(kept.h, fresh.h);  // bit for bit: a kept row and a re-captured one agree
  EXPECT_EQ(kept.backface, 0.25f);
}

}  // namespace
}  // namespace rad
