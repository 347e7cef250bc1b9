// Transport rows against direct evaluation: a row built from samples and applied to a
// lightmap equals the sum of the samples' bilinear lookups times their albedo
// (Lightmap::Sample), the budget is enforced, and a kept row applies exactly as a fresh one.
#include "core/bake/transport.h"

#include <random>
#include <thread>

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
  const vec3 kd[3] = {vec3(0.7f, 0.2f, 0.1f), vec3(0.5f), vec3(0.1f, 0.9f, 0.3f)};
  dvec3 expect(0.0);
  for (int s = 0; s < 6000; ++s) {
    const int page = s % 3;
    const vec2 uv(static_cast<float>(u01(rng)), static_cast<float>(u01(rng)));
    const double w = 1e-4 * (1 + s % 7);
    const dvec3 sample(lm.Sample(page, uv));
    if (s % 4 == 3) {  // a textured pixel: its own albedo, RGB weight
      const dvec3 albedo(0.3, 0.6, 0.9 * (s % 2));
      b.AddRgbSample(page, uv, albedo * w);
      expect += albedo * w * sample;
    } else {
      const int group = s % 3;
      b.AddSample(page, uv, w, group, kd[group]);
      expect += dvec3(kd[group]) * w * sample;
    }
  }
  const TransportRowView row = b.Finish();
  EXPECT_EQ(row.segment_count, 4u);  // rgb + three materials
  EXPECT_TRUE(row.segments[0].rgb);
  const vec3 constant(0.25f, 0.5f, 0.125f);
  const GatherValue v = ApplyTransport(constant, 0.0f, row, lm);
  for (int c = 0; c < 3; ++c)
    EXPECT_NEAR(v.h[c], expect[c] + constant[c], 1e-5 * (expect[c] + constant[c])) << c;
  // Within a segment each texel appears once.
  const TransportEntry* e = row.entries;
  for (uint32_t s = 0; s < row.segment_count; ++s) {
    if (row.segments[s].rgb) continue;
    std::vector<int> seen(lm.texels.size(), 0);
    for (uint32_t k = 0; k < row.segments[s].count; ++k, ++e) EXPECT_EQ(++seen[e->texel], 1);
  }
  // Clear() resets.
  b.Clear();
  EXPECT_EQ(b.Finish().segment_count, 0u);
}

TEST(Transport, StoreKeepsRowsWithinTheBudgetAndAppliesThemExactly) {
  const Lightmap lm = RandomLightmap(16, 16, 1, 3);
  TransportRowBuilder b(16, 16, 1);
  b.AddSample(0, vec2(0.3f, 0.6f), 0.5, 2, vec3(0.5f, 0.25f, 0.125f));
  b.AddRgbSample(0, vec2(0.9f, 0.1f), dvec3(0.1, 0.2, 0.3));
  const TransportRow row = TransportRow::CopyOf(b.Finish());
  EXPECT_EQ(row.entries.size(), 4u);
  EXPECT_EQ(row.rgb_entries.size(), 4u);
  EXPECT_EQ(TransportStore::RowBytes(row.view()),
            static_cast<int64_t>(2 * sizeof(TransportSegment) + 4 * 8 + 4 * 16));
  const int64_t base = TransportStore(10, 1 << 20).bytes();  // the per-texel index
  // Room for two rows (their entries, segments and 48-byte index records).
  TransportStore store(10, base + 2 * (TransportStore::RowBytes(row.view()) + 48));
  EXPECT_FALSE(store.Has(3));
  ASSERT_TRUE(store.Add(3, vec3(1.0f), 0.25f, row.view()));
  ASSERT_TRUE(store.Add(7, vec3(0.0f), 0.0f, row.view()));
  EXPECT_FALSE(store.Add(8, vec3(0.0f), 0.0f, row.view())) << "over the budget";
  EXPECT_FALSE(store.Has(8));
  EXPECT_EQ(store.rows(), 2);
  EXPECT_EQ(store.entries(), 16);
  const GatherValue kept = store.Apply(3, lm);
  const GatherValue fresh = ApplyTransport(vec3(1.0f), 0.25f, row.view(), lm);
  EXPECT_EQ(kept.h, fresh.h);  // bit for bit: a kept row and a re-captured one agree
  EXPECT_EQ(kept.backface, 0.25f);
}

TEST(Transport, ReservedRowsFilledOutOfOrderOnThreadsApplyAsAddedOnes) {
  const Lightmap lm = RandomLightmap(16, 16, 1, 5);
  std::vector<TransportRow> rows;
  TransportRowBuilder b(16, 16, 1);
  for (int r = 0; r < 6; ++r) {
    b.Clear();
    for (int k = 0; k <= r; ++k)
      b.AddSample(0, vec2(0.05f + 0.15f * k, 0.9f - 0.1f * r), 0.1 * (k + 1), k % 2,
                  vec3(0.5f, 0.25f, 0.125f * (k + 1)));
    rows.push_back(TransportRow::CopyOf(b.Finish()));
  }
  // Room for rows 0..3 only: Reserve decides in order, whatever order the fills come in.
  int64_t need = TransportStore(6, 1 << 20).bytes();
  for (int r = 0; r < 4; ++r) need += TransportStore::RowBytes(rows[r].view()) + 48;
  TransportStore added(6, need), reserved(6, need);
  for (int r = 0; r < 6; ++r) {
    const bool a = added.Add(r, vec3(0.1f * r), 0.01f * r, rows[r].view());
    const bool v = reserved.Reserve(r, vec3(0.1f * r), 0.01f * r, rows[r].view());
    EXPECT_EQ(a, v) << "row " << r;
    EXPECT_EQ(v, r < 4) << "row " << r;
  }
  std::vector<std::thread> fills;
  for (int r = 3; r >= 0; --r) fills.emplace_back([&, r] { reserved.Fill(r, rows[r].view()); });
  for (std::thread& t : fills) t.join();
  EXPECT_EQ(reserved.rows(), 4);
  EXPECT_EQ(reserved.bytes(), added.bytes());
  EXPECT_EQ(reserved.entries(), added.entries());
  for (uint32_t r = 0; r < 4; ++r) {
    const GatherValue x = reserved.Apply(r, lm), y = added.Apply(r, lm);
    EXPECT_EQ(x.h, y.h) << "row " << r;
    EXPECT_EQ(x.backface, y.backface);
    EXPECT_NE(x.h, vec3(0.1f * r)) << "the row's entries were applied, not only its constant";
  }
}

}  // namespace
}  // namespace rad
