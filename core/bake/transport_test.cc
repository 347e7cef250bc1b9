// Transport rows against direct evaluation: a row built from samples and applied to a
// lightmap equals the sum of the samples' bilinear lookups times their albedo
// (Lightmap::Sample) plus the direct term computed by hand, the budget is enforced, a kept
// row applies exactly as a fresh one, a relit store applies its rows with the new materials,
// and the transport key separates what rows depend on from what they do not.
#include "core/bake/transport.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "core/scene/scene_loader.h"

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

// A row's scalar entries, unpacked: (segment, texel, weight) in the row's order.
struct Unpacked {
  uint32_t segment, texel;
  float weight;
};
// Decoded here from the format's description (core/bake/transport.h), byte by byte.
std::vector<Unpacked> Unpack(const TransportRowView& row) {
  std::vector<Unpacked> out;
  const uint8_t* p = row.packed;
  for (uint32_t s = 0; s < row.segment_count; ++s) {
    if (row.segments[s].rgb()) continue;
    const uint32_t count = row.segments[s].count;
    const uint8_t* steps = p + 3 * count;
    uint32_t texel = 0;
    for (uint32_t k = 0; k < count; ++k, p += 3) {
      const uint32_t v = p[0] + 256u * p[1] + 65536u * p[2];
      if (v >= (1u << 23)) {
        texel += 1;
      } else if (*steps != 0) {
        texel += *steps++;
      } else {
        ++steps;
        texel = steps[0] + 256u * steps[1] + 65536u * steps[2] + 16777216u * steps[3];
        steps += 4;
      }
      // Bits 22..17: the exponent e + 63 (w in [2^e, 2^(e+1))), 16..0: the mantissa's top 17.
      const int exponent = static_cast<int>((v >> 17) & 63) - 63;
      const double mantissa = 1.0 + static_cast<double>(v & 0x1ffff) / (1 << 17);
      out.push_back({s, texel, static_cast<float>(std::ldexp(mantissa, exponent))});
    }
    p = steps;
  }
  // Every byte read, and the 0 after the last segment.
  if (!out.empty()) {
    EXPECT_EQ(*p, 0);
    ++p;
  }
  EXPECT_EQ(p, row.packed + row.packed_bytes) << "every byte read";
  return out;
}

TEST(Transport, RowEqualsTheSumOfBilinearLookups) {
  const Lightmap lm = RandomLightmap(37, 23, 3, 1);
  TransportRowBuilder b(lm.width, lm.height, lm.pages);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u01(-0.1, 1.1);  // also past the edges (clamped)
  TransportMaterials m;
  m.kd = {vec3(0.7f, 0.2f, 0.1f), vec3(0.5f), vec3(0.1f, 0.9f, 0.3f), vec3(0.0f)};
  m.ke = {vec3(0.0f), vec3(0.0f), vec3(0.0f), vec3(4.0f, 2.0f, 1.0f)};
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
      b.AddSample(page, uv, w, group);
      expect += dvec3(m.kd[group]) * w * sample;
    }
  }
  // The emitter (material 3): 30% of its unoccluded weight visible, exact form factor 0.02 in
  // two triangles: direct = Ke x 0.02 x 0.3.
  b.AddEmitterPixel(3, 0.01, false);
  b.AddEmitterPixel(3, 0.02, true);
  b.AddEmitterPixel(3, 0.0133333333333333, true);
  b.AddFormFactor(3, 0.015);
  b.AddFormFactor(3, 0.005);
  b.AddBackface(0.125);
  const TransportRowView row = b.Finish();
  EXPECT_EQ(row.segment_count, 4u);  // rgb + three materials
  EXPECT_TRUE(row.segments[0].rgb());
  ASSERT_EQ(row.emitter_count, 1u);
  EXPECT_EQ(row.emitters[0].material, 3u);
  EXPECT_EQ(row.backface, 0.125f);
  const GatherValue v = ApplyTransport(row, lm, m);
  for (int c = 0; c < 3; ++c) {
    const double direct = m.ke[3][c] * 0.02 * 0.3;
    EXPECT_NEAR(v.h[c], expect[c] + direct, 1e-5 * (expect[c] + direct)) << c;
  }
  EXPECT_EQ(v.backface, 0.125f);
  // Within a segment texels increase (each appears once); the rgb entries too.
  const std::vector<Unpacked> entries = Unpack(row);
  for (size_t i = 1; i < entries.size(); ++i) {
    if (entries[i].segment == entries[i - 1].segment) {
      EXPECT_LT(entries[i - 1].texel, entries[i].texel) << i;
    }
  }
  for (uint32_t k = 1; k < row.segments[0].count; ++k)
    EXPECT_LT(row.rgb_entries[k - 1].texel, row.rgb_entries[k].texel) << k;
  // Clear() resets.
  b.Clear();
  const TransportRowView cleared = b.Finish();
  EXPECT_EQ(cleared.segment_count, 0u);
  EXPECT_EQ(cleared.emitter_count, 0u);
  EXPECT_EQ(cleared.backface, 0.0f);
}

// The packed entries: texels in increasing order whatever order they were touched in, steps of
// 1..255 in one word and others (and the first, from texel 0) escaped, weights within 2^-17
// of their double sums and summing to no more than those, taps of weight 0 left out.
TEST(Transport, PackedEntriesKeepTexelsInOrderAndWeightsTo17Bits) {
  const int w = 1024, h = 3;  // centres exact in float
  TransportRowBuilder b(w, h, 1);
  // Texel centres ((x + 0.5) / w): one tap of weight 1, three of 0.
  auto centre = [&](int x, int y) {
    return vec2((static_cast<float>(x) + 0.5f) / w, (static_cast<float>(y) + 0.5f) / h);
  };
  const int xs[] = {700, 3, 4, 259, 260, 999, 0, 515};  // steps 1, 255, 256, ... once sorted
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> u(1e-9, 1.0);
  std::vector<std::pair<uint32_t, double>> expect;
  for (int x : xs) {
    const double weight = u(rng);
    b.AddSample(0, centre(x, 1), weight, 0);
    expect.emplace_back(static_cast<uint32_t>(w + x), weight);
  }
  b.AddSample(0, centre(515, 1), 0.25, 0);  // the same texel again: summed
  expect.back().second += 0.25;
  std::sort(expect.begin(), expect.end());
  const TransportRowView row = b.Finish();
  ASSERT_EQ(row.segment_count, 1u);
  const std::vector<Unpacked> got = Unpack(row);
  ASSERT_EQ(got.size(), expect.size());
  double got_sum = 0, exact_sum = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].texel, expect[i].first) << i;
    const double larger = std::max(expect[i].second, i > 0 ? expect[i - 1].second : 0.0);
    EXPECT_NEAR(got[i].weight, expect[i].second, larger * std::ldexp(1.0, -17)) << i;
    got_sum += got[i].weight;
    exact_sum += expect[i].second;
  }
  // Truncation with error diffusion: never more than the exact sum, short of it by under
  // 2^-17 of the last weight.
  EXPECT_LE(got_sum, exact_sum);
  EXPECT_LT(exact_sum - got_sum, expect.back().second * std::ldexp(1.0, -17));
  // Texels 1024 (an escape: 5 step bytes), 1027 (+3: 1), 1028 (+1: 0), 1283 (+255: 1), 1284
  // (+1: 0), 1539 (+255: 1), 1724 (+185: 1), 2023 (+299, an escape: 5): 8 entries of 3 bytes,
  // 14 step bytes, and the 0 after them.
  EXPECT_EQ(row.packed_bytes, 39u);
}

// Each entry is its texel's sum, for its material, of the bilinear taps of every sample on
// that material (computed here tap by tap, Lightmap::Sample's weights): samples of three
// materials and textured ones, texels shared by materials across chart borders, lookups
// clamped at the pages' edges, two pages, a builder reused over rounds; dense and keyed sums.
TEST(Transport, EntriesAreTheirTexelsSumsOfBilinearTaps) {
  for (const bool dense : {true, false}) {
    SCOPED_TRACE(dense ? "dense" : "keyed");
    const int w = 29, h = 17, pages = 2;
    TransportRowBuilder b(w, h, pages, dense);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u01(-0.05, 1.05);
    for (int round = 0; round < 3; ++round) {
      b.Clear();
      std::map<std::pair<int, uint32_t>, double> scalar;  // (material, texel)
      std::map<uint32_t, dvec3> rgb;
      for (int s = 0; s < 3000; ++s) {
        const int page = s % 2;
        const vec2 uv(static_cast<float>(u01(rng)), static_cast<float>(u01(rng)));
        const double weight = 1e-4 * (1 + s % 5);
        const bool textured = s % 7 == 6;
        const dvec3 albedo(0.2, 0.4, 0.6);
        if (textured) {
          b.AddRgbSample(page, uv, albedo * weight);
        } else {
          b.AddSample(page, uv, weight, s % 3);
        }
        // The taps, as Lightmap::Sample.
        const float x = std::clamp(uv.x * w - 0.5f, 0.0f, w - 1.0f);
        const float y = std::clamp(uv.y * h - 0.5f, 0.0f, h - 1.0f);
        const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
        const double tx = x - x0, ty = y - y0;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx) {
            const int xx = std::min(x0 + dx, w - 1), yy = std::min(y0 + dy, h - 1);
            const double tap = (dy ? ty : 1 - ty) * (dx ? tx : 1 - tx);
            if (tap == 0) continue;
            const auto texel = static_cast<uint32_t>((page * h + yy) * w + xx);
            if (textured) {
              rgb[texel] += albedo * weight * tap;
            } else {
              scalar[{s % 3, texel}] += weight * tap;
            }
          }
      }
      const TransportRowView row = b.Finish();
      ASSERT_EQ(row.segment_count, 4u);
      ASSERT_TRUE(row.segments[0].rgb());
      ASSERT_EQ(row.segments[0].count, rgb.size());
      size_t i = 0;
      for (const auto& [texel, sum] : rgb) {
        EXPECT_EQ(row.rgb_entries[i].texel, texel) << i;
        for (int c = 0; c < 3; ++c)
          EXPECT_NEAR(row.rgb_entries[i].weight[c], sum[c], 1e-6 * sum[c]) << i << " " << c;
        ++i;
      }
      const std::vector<Unpacked> got = Unpack(row);
      ASSERT_EQ(got.size(), scalar.size());
      auto expect = scalar.begin();
      double previous = 0;
      for (size_t k = 0; k < got.size(); ++k, ++expect) {
        const auto& [key, sum] = *expect;
        EXPECT_EQ(row.segments[got[k].segment].material, static_cast<uint32_t>(key.first)) << k;
        EXPECT_EQ(got[k].texel, key.second) << k;
        if (k > 0 && got[k].segment != got[k - 1].segment) previous = 0;
        // Packed: within 2^-17 of the larger of its own and the previous entry's sum.
        EXPECT_NEAR(got[k].weight, sum, std::max(sum, previous) * std::ldexp(1.0, -17)) << k;
        previous = sum;
      }
    }
  }
}

// Dense and keyed sums build the same rows: the same packed bytes, entries and weights, bit for bit
// (samples of three materials, textured ones, texels touched by two materials); FinishInto
// gives Finish's row.
TEST(Transport, DenseAndKeyedSumsBuildTheSameRows) {
  TransportRowBuilder dense(29, 17, 2, true), keyed(29, 17, 2, false);
  TransportRow b;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u01(-0.05, 1.05);
  for (int round = 0; round < 3; ++round) {
    dense.Clear();
    keyed.Clear();
    for (int s = 0; s < 3000; ++s) {
      const int page = s % 2;
      const vec2 uv(static_cast<float>(u01(rng)), static_cast<float>(u01(rng)));
      const double w = 1e-4 * (1 + s % 5);
      if (s % 7 == 6) {
        dense.AddRgbSample(page, uv, dvec3(0.2, 0.4, 0.6) * w);
        keyed.AddRgbSample(page, uv, dvec3(0.2, 0.4, 0.6) * w);
      } else {
        dense.AddSample(page, uv, w, s % 3);
        keyed.AddSample(page, uv, w, s % 3);
      }
    }
    const TransportRow a = TransportRow::CopyOf(dense.Finish());
    keyed.FinishInto(&b);  // and FinishInto as Finish, its arrays going back and forth
    ASSERT_EQ(a.segments.size(), b.segments.size());
    for (size_t i = 0; i < a.segments.size(); ++i) {
      EXPECT_EQ(a.segments[i].material, b.segments[i].material);
      EXPECT_EQ(a.segments[i].count, b.segments[i].count);
    }
    EXPECT_EQ(a.packed, b.packed);
    ASSERT_EQ(a.rgb_entries.size(), b.rgb_entries.size());
    EXPECT_EQ(0, std::memcmp(a.rgb_entries.data(), b.rgb_entries.data(),
                             a.rgb_entries.size() * sizeof(TransportRgbEntry)));
    EXPECT_GT(a.packed.size(), 3000u);
  }
}

// Finish with a value sums the row on the lightmap as it packs it: the same bits as
// ApplyTransport on the finished row (the same products in the same order), with rgb entries,
// several materials, a material whose every tap weighs less than a packed weight can hold
// (its segment dropped), emitters, sky and back faces; dense and keyed sums.
TEST(Transport, FinishWithValueIsApplyTransportToTheBit) {
  const Lightmap lm = RandomLightmap(31, 19, 2, 8);
  TransportMaterials m;
  m.kd = {vec3(0.7f, 0.2f, 0.1f), vec3(0.5f), vec3(0.1f, 0.9f, 0.3f), vec3(0.3f), vec3(0.0f)};
  m.ke = {vec3(0.0f), vec3(0.0f), vec3(0.0f), vec3(0.0f), vec3(4.0f, 2.0f, 1.0f)};
  m.sky = vec3(0.25f, 0.5f, 1.0f);
  for (const bool dense : {true, false}) {
    TransportRowBuilder with(lm.width, lm.height, lm.pages, dense),
        plain(lm.width, lm.height, lm.pages, dense);
    std::uniform_real_distribution<double> u01(-0.05, 1.05);
    for (int round = 0; round < 200; ++round) {  // many: a float result hides most slips
      with.Clear();
      plain.Clear();
      for (TransportRowBuilder* b : {&with, &plain}) {
        std::mt19937 r(round);
        for (int s = 0; s < 600; ++s) {
          const int page = s % 2;
          const vec2 uv(static_cast<float>(u01(r)), static_cast<float>(u01(r)));
          const double w = 1e-4 * (1 + s % 5);
          if (s % 7 == 6) {
            b->AddRgbSample(page, uv, dvec3(0.2, 0.4, 0.6) * w);
          } else if (s % 11 == 10) {
            b->AddSample(page, uv, 1e-24, 3);  // all under 2^-62: material 3 keeps no entry
          } else {
            b->AddSample(page, uv, w, s % 3);
          }
        }
        b->AddEmitterPixel(4, 0.01, false);
        b->AddEmitterPixel(4, 0.03, true);
        b->AddFormFactor(4, 0.02);
        b->AddSky(dvec3(0.01, 0.02, 0.03));
        b->AddBackface(0.05);
      }
      GatherValue summed;
      TransportRow a, b;
      with.FinishInto(&a, &lm, &m, &summed);
      plain.FinishInto(&b);
      EXPECT_EQ(a.packed, b.packed);
      ASSERT_EQ(a.segments.size(), 4u);  // rgb, materials 0..2 (not 3)
      const GatherValue applied = ApplyTransport(b.view(), lm, m);
      EXPECT_EQ(std::memcmp(&summed.h, &applied.h, sizeof applied.h), 0)
          << "dense " << dense << " round " << round << ": " << summed.h.r << " " << applied.h.r;
      EXPECT_EQ(summed.backface, applied.backface);
      EXPECT_GT(applied.h.r, 0.0f);
    }
  }
}

// Two emitting materials of other colours: per channel (sum Ke F)(sum Ke V)/(sum Ke U), the
// exact form factors of all emitters times their Ke-weighted visibility; without the
// emitters-alone weights (U = 0) the plain hemicube's sum Ke V.
TEST(Transport, DirectTermWeighsEachEmitterByItsKe) {
  TransportRowBuilder b(4, 4, 1);
  b.AddEmitterPixel(0, 0.04, false);  // material 0: fully visible
  b.AddEmitterPixel(0, 0.04, true);
  b.AddFormFactor(0, 0.05);
  b.AddEmitterPixel(2, 0.01, false);  // material 2: a quarter visible
  b.AddEmitterPixel(2, 0.04, true);
  b.AddFormFactor(2, 0.03);
  const TransportRow row = TransportRow::CopyOf(b.Finish());
  ASSERT_EQ(row.emitters.size(), 2u);
  TransportMaterials m;
  m.kd.assign(3, vec3(0.5f));
  m.ke = {vec3(10.0f, 0.0f, 1.0f), vec3(0.0f), vec3(1.0f, 0.0f, 10.0f)};
  const vec3 d = TransportDirect(row.view(), m);
  const double a[3] = {10 * 0.05 + 1 * 0.03, 0, 1 * 0.05 + 10 * 0.03};
  const double v[3] = {10 * 0.04 + 1 * 0.01, 0, 1 * 0.04 + 10 * 0.01};
  const double u[3] = {10 * 0.04 + 1 * 0.04, 0, 1 * 0.04 + 10 * 0.04};
  EXPECT_NEAR(d.r, a[0] * v[0] / u[0], 1e-7);
  EXPECT_EQ(d.g, 0.0f);
  EXPECT_NEAR(d.b, a[2] * v[2] / u[2], 1e-7);
  TransportRowBuilder plain(4, 4, 1);
  plain.AddEmitterPixel(0, 0.04, false);
  plain.AddEmitterPixel(2, 0.01, false);
  const vec3 p = TransportDirect(plain.Finish(), m);
  EXPECT_NEAR(p.r, 10 * 0.04 + 1 * 0.01, 1e-7);
  EXPECT_NEAR(p.b, 1 * 0.04 + 10 * 0.01, 1e-7);
}

// Materials 0..2 untextured, 1 emitting.
TransportMaterials ThreeMaterials(vec3 kd2, vec3 ke1) {
  TransportMaterials m;
  m.kd = {vec3(0.5f), vec3(0.2f), kd2};
  m.ke = {vec3(0.0f), ke1, vec3(0.0f)};
  return m;
}

TEST(Transport, StoreKeepsRowsWithinTheBudgetAndAppliesThemExactly) {
  const Lightmap lm = RandomLightmap(16, 16, 1, 3);
  TransportRowBuilder b(16, 16, 1);
  b.AddSample(0, vec2(0.3f, 0.6f), 0.5, 2);
  b.AddRgbSample(0, vec2(0.9f, 0.1f), dvec3(0.1, 0.2, 0.3));
  b.AddEmitterPixel(1, 0.1, false);
  b.AddBackface(0.25);
  const TransportRow row = TransportRow::CopyOf(b.Finish());
  // Texels 148 (148 from texel 0: 4 bytes), 149 (+1: 3), 164 (+15: 4), 165 (+1: 3) of the
  // 16 x 16 page, and the 0 after them.
  EXPECT_EQ(row.packed.size(), 15u);
  EXPECT_EQ(row.rgb_entries.size(), 4u);
  EXPECT_EQ(TransportStore::RowBytes(row.view()),
            static_cast<int64_t>(2 * sizeof(TransportSegment) + 15 + 4 * 16 + 16));
  const TransportMaterials m = ThreeMaterials(vec3(0.5f, 0.25f, 0.125f), vec3(2.0f));
  const int64_t base = TransportStore(10, 1 << 20, m).bytes();  // the per-texel index
  // Room for two rows (their entries, segments, emitters, sky and 64-byte index records).
  TransportStore store(10, base + 2 * (TransportStore::RowBytes(row.view()) + 64), m);
  EXPECT_FALSE(store.Has(3));
  ASSERT_TRUE(store.Add(3, row.view()));
  ASSERT_TRUE(store.Add(7, row.view()));
  EXPECT_FALSE(store.Add(8, row.view())) << "over the budget";
  EXPECT_FALSE(store.Has(8));
  EXPECT_EQ(store.rows(), 2);
  EXPECT_EQ(store.entries(), 16);
  const GatherValue kept = store.Apply(3, lm);
  const GatherValue fresh = ApplyTransport(row.view(), lm, m);
  EXPECT_EQ(kept.h, fresh.h);  // bit for bit: a kept row and a re-captured one agree
  EXPECT_EQ(kept.backface, 0.25f);
}

// Relight: the same kept rows with another Kd and Ke give what the row gives with them,
// which is the hand-computed value of the new materials (rows do not hold Kd or Ke).
TEST(Transport, RelitStoreAppliesItsRowsWithTheNewMaterials) {
  const Lightmap lm = RandomLightmap(16, 16, 1, 4);
  TransportRowBuilder b(16, 16, 1);
  const vec2 at(0.4f, 0.7f);
  b.AddSample(0, at, 0.5, 2);
  b.AddEmitterPixel(1, 0.1, false);
  const TransportRow row = TransportRow::CopyOf(b.Finish());
  const TransportMaterials before = ThreeMaterials(vec3(0.5f), vec3(1.0f));
  const TransportMaterials after = ThreeMaterials(vec3(0.1f, 0.6f, 0.3f), vec3(3.0f, 2.0f, 0.0f));
  TransportStore store(4, 1 << 20, before);
  ASSERT_TRUE(store.Add(1, row.view()));
  store.SetMaterials(after);
  const GatherValue relit = store.Apply(1, lm);
  EXPECT_EQ(relit.h, ApplyTransport(row.view(), lm, after).h);
  const vec3 sample = lm.Sample(0, at);
  for (int c = 0; c < 3; ++c) {
    const double expect = after.kd[2][c] * 0.5 * sample[c] + after.ke[1][c] * 0.1;
    EXPECT_NEAR(relit.h[c], expect, 1e-5 * (1 + expect)) << c;  // weights to 2^-17
  }
  EXPECT_NE(relit.h, ApplyTransport(row.view(), lm, before).h);
}

TEST(Transport, ReservedRowsFilledOutOfOrderOnThreadsApplyAsAddedOnes) {
  const Lightmap lm = RandomLightmap(16, 16, 1, 5);
  std::vector<TransportRow> rows;
  TransportRowBuilder b(16, 16, 1);
  for (int r = 0; r < 6; ++r) {
    b.Clear();
    for (int k = 0; k <= r; ++k)
      b.AddSample(0, vec2(0.05f + 0.15f * k, 0.9f - 0.1f * r), 0.1 * (k + 1), k % 2 == 0 ? 0 : 2);
    b.AddEmitterPixel(1, 0.1 * r, false);
    b.AddBackface(0.01 * r);
    rows.push_back(TransportRow::CopyOf(b.Finish()));
  }
  // Room for rows 0..3 only: Reserve decides in order, whatever order the fills come in.
  const TransportMaterials m = ThreeMaterials(vec3(0.5f, 0.25f, 0.125f), vec3(1.0f));
  int64_t need = TransportStore(6, 1 << 20, m).bytes();
  for (int r = 0; r < 4; ++r) need += TransportStore::RowBytes(rows[r].view()) + 64;
  TransportStore added(6, need, m), reserved(6, need, m);
  for (int r = 0; r < 6; ++r) {
    const bool a = added.Add(r, rows[r].view());
    const bool v = reserved.Reserve(r, rows[r].view());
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
    EXPECT_NE(x.h, vec3(0.1f * r)) << "the row's entries were applied, not only its direct term";
  }
}

// What rows depend on changes the key; what they do not (untextured Kd, Ke, the solve's
// settings) keeps it.
TEST(Transport, KeyChangesWithWhatRowsDependOnOnly) {
  auto loaded = LoadScene(std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.obj");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const Scene scene = *loaded;
  AtlasOptions ao;
  ao.texel_size = 40;
  auto atlas = BuildAtlas(scene, ao);
  ASSERT_TRUE(atlas.ok()) << atlas.status();
  BakeSettings bs;
  bs.texel_size = 40;
  bs.hemicube_resolution = 32;
  const std::string key = TransportKey(scene, *atlas, bs);
  EXPECT_EQ(key.size(), 64u);
  EXPECT_EQ(TransportKey(scene, *atlas, bs), key);
  int light = -1, wall = -1;
  for (size_t m = 0; m < scene.materials.size(); ++m)
    (scene.materials[m].Emissive() ? light : wall) = static_cast<int>(m);
  ASSERT_GE(light, 0);
  ASSERT_GE(wall, 0);
  {  // relight: colours and intensities
    Scene s = scene;
    s.materials[light].ke *= vec3(0.5f, 1.0f, 2.0f);
    s.materials[wall].kd = vec3(0.1f, 0.7f, 0.2f);
    BakeSettings other = bs;
    other.tolerance = 1e-4;
    other.max_passes = 3;
    other.adaptive_step = 1;
    other.transport_memory_mb = 1;
    EXPECT_EQ(TransportKey(s, *atlas, other), key);
  }
  {
    BakeSettings other = bs;
    other.hemicube_resolution = 64;
    EXPECT_NE(TransportKey(scene, *atlas, other), key) << "hemicube resolution";
  }
  {
    Scene s = scene;
    s.positions[0].x += 1e-3f;
    EXPECT_NE(TransportKey(s, *atlas, bs), key) << "geometry";
  }
  {
    Scene s = scene;
    s.materials[wall].ke = vec3(1.0f);
    EXPECT_NE(TransportKey(s, *atlas, bs), key) << "a new emitter";
  }
  {
    Scene s = scene;
    s.materials[wall].kd = vec3(0.0f);
    EXPECT_NE(TransportKey(s, *atlas, bs), key) << "a black material (its pixels keep no entries)";
  }
  {
    Scene s = scene;
    Texture t;
    t.width = t.height = 2;
    t.texels.assign(4, vec3(0.5f));
    s.textures.push_back(t);
    s.materials[wall].kd_texture = 0;
    const std::string textured = TransportKey(s, *atlas, bs);
    EXPECT_NE(textured, key) << "a texture";
    s.materials[wall].kd *= 0.5f;
    EXPECT_NE(TransportKey(s, *atlas, bs), textured) << "a textured material's Kd is in its rows";
    s.materials[wall].kd *= 2.0f;
    s.textures[0].texels[3] = vec3(0.25f);
    EXPECT_NE(TransportKey(s, *atlas, bs), textured) << "the texture's texels";
  }
  {
    AtlasOptions finer = ao;
    finer.texel_size = 30;
    auto other = BuildAtlas(scene, finer);
    ASSERT_TRUE(other.ok());
    EXPECT_NE(TransportKey(scene, *other, bs), key) << "the atlas";
  }
}

}  // namespace
}  // namespace rad
