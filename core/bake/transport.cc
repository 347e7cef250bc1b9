#include "core/bake/transport.h"

#include <algorithm>
#include <cstring>
#include <type_traits>

#include "core/util/build_info.h"
#include "core/util/check.h"
#include "core/util/sha256.h"

namespace rad {
namespace {

// A row's value from its segments' sum `h`: + the direct term and the sky.
GatherValue RowValue(const double h[3], const TransportRowView& row, const TransportMaterials& m) {
  const vec3 direct = TransportDirect(row, m);
  GatherValue v;
  for (int c = 0; c < 3; ++c)
    v.h[c] = static_cast<float>(h[c] + direct[c] +
                                static_cast<double>(row.sky[c]) * static_cast<double>(m.sky[c]));
  v.backface = row.backface;
  return v;
}

}  // namespace

TransportRowBuilder::TransportRowBuilder(int w, int h, int pages, bool dense)
    : grid_{w,
            h,
            pages,
            static_cast<uint32_t>(static_cast<uint64_t>(w) * h * pages),
            static_cast<float>(w),
            static_cast<float>(h),
            static_cast<float>(w - 1),
            static_cast<float>(h - 1)},
      dense_(dense),
      first_group_(dense ? static_cast<size_t>(w) * h * pages : 0, kUntouched),
      first_acc_(first_group_.size(), 0.0),
      slot_(static_cast<size_t>(w) * h * pages, -1),
      touched_((slot_.size() + 63) / 64, 0),
      touched_words_((touched_.size() + 63) / 64, 0) {
  RAD_CHECK_LE(static_cast<uint64_t>(w) * h * pages, kMaxTexels);
}

template <typename F>
void TransportRowBuilder::TakeTouched(F f) {
  for (size_t i = 0; i < touched_words_.size(); ++i) {
    for (uint64_t words = touched_words_[i]; words != 0; words &= words - 1) {
      const size_t word = i * 64 + static_cast<size_t>(__builtin_ctzll(words));
      for (uint64_t bits = touched_[word]; bits != 0; bits &= bits - 1) {
        const auto texel = static_cast<uint32_t>(word * 64 + __builtin_ctzll(bits));
        f(texel);
        if (dense_) first_group_[texel] = kUntouched;
        slot_[texel] = -1;
      }
      touched_[word] = 0;
    }
    touched_words_[i] = 0;
  }
}

void TransportRowBuilder::Clear() {
  TakeTouched([](uint32_t) {});  // nothing after a Finish
  keys_.clear();
  acc_.clear();
  rgb_acc_.clear();
  for (int32_t g : groups_) {
    group_segment_[g] = -1;
    group_entries_[g] = 0;
  }
  groups_.clear();
  last_group_ = -1;
  for (const EmitterSums& e : emitter_sums_) emitter_slot_[e.material] = -1;
  emitter_sums_.clear();
  backface_ = 0;
  sky_ = dvec3(0.0);
}

TransportRowBuilder::EmitterSums& TransportRowBuilder::Emitter(int material) {
  RAD_CHECK_GE(material, 0);
  if (static_cast<size_t>(material) >= emitter_slot_.size()) emitter_slot_.resize(material + 1, -1);
  int32_t& slot = emitter_slot_[material];
  if (slot < 0) {
    slot = static_cast<int32_t>(emitter_sums_.size());
    emitter_sums_.push_back({material, 0, 0, 0});
  }
  return emitter_sums_[slot];
}

void TransportRowBuilder::AddEmitterPixel(int material, double w, bool unoccluded) {
  EmitterSums& e = Emitter(material);
  (unoccluded ? e.unoccluded : e.visible) += w;
}

void TransportRowBuilder::AddFormFactor(int material, double f) {
  Emitter(material).form_factor += f;
}

TransportRowBuilder::Key& TransportRowBuilder::Touch(uint32_t texel, int group) {
  int32_t k = slot_[texel];
  while (k >= 0 && keys_[k].group != group) k = keys_[k].next;
  if (k >= 0) return keys_[k];
  uint32_t acc;
  if (group < 0) {
    acc = static_cast<uint32_t>(rgb_acc_.size());
    rgb_acc_.push_back(dvec3(0.0));
  } else {
    acc = static_cast<uint32_t>(acc_.size());
    acc_.push_back(0.0);
  }
  keys_.push_back({texel, group, slot_[texel], acc});
  slot_[texel] = static_cast<int32_t>(keys_.size() - 1);
  Mark(texel);
  if (group >= 0) {
    NoteGroup(group);
    ++group_entries_[group];
  }
  return keys_.back();
}

void TransportRowBuilder::AddOtherTap(uint32_t texel, int32_t group, double v) {
  // (Samples::Tap made the dense sum on the texel's first touch.)
  const int32_t k = slot_[texel];
  acc_[k >= 0 && keys_[k].group == group ? keys_[k].acc : Touch(texel, group).acc] += v;
}

void TransportRowBuilder::AddRgbSample(const Corner& corner, const dvec3& w) {
  const Lookup l = Bilinear(grid_, corner);
  for (int j = 0; j < 4; ++j) rgb_acc_[Touch(l.texel[j], -1).acc] += w * l.weight[j];
}

TransportRowView TransportRowBuilder::Finish() {
  return FinishRow<false>(nullptr, nullptr, nullptr);
}

TransportRowView TransportRowBuilder::Finish(const Lightmap& lightmap, const TransportMaterials& m,
                                             GatherValue* value) {
  return FinishRow<true>(&lightmap, &m, value);
}

template <bool kApply>
TransportRowView TransportRowBuilder::FinishRow(const Lightmap* lightmap,
                                                const TransportMaterials* m, GatherValue* value) {
  // Segments: rgb first, then the scalar groups by material, each packed in texel order.
  segments_.clear();
  if (!rgb_acc_.empty()) segments_.push_back({TransportSegment::kRgb, 0});
  std::sort(groups_.begin(), groups_.end());
  const size_t first_scalar = segments_.size();
  for (size_t s = 0; s < groups_.size(); ++s) {
    group_segment_[groups_[s]] = static_cast<int32_t>(s);
    segments_.push_back({static_cast<uint32_t>(groups_[s]), 0});
  }
  if (group_weights_.size() < groups_.size()) {
    group_weights_.resize(groups_.size());
    group_steps_.resize(groups_.size());
  }
  // Truncation with error diffusion: what packing leaves out of a weight (>= 0) is added to the
  // segment's next one, so the packed weights of a segment sum to its exact sum less under one
  // unit of the last one, never more (packing gains no energy: a white furnace stays at or
  // under its closed form). packs_ holds each segment's state (where its next weight and step
  // go, its last texel, carry).
  packs_.clear();
  for (size_t s = 0; s < groups_.size(); ++s) {
    const size_t entries = group_entries_[groups_[s]];
    // 3 bytes a weight, and the byte a weight's 4-byte store writes beyond it; 5 bytes a step.
    std::vector<uint8_t>& weights = group_weights_[s];
    std::vector<uint8_t>& steps = group_steps_[s];
    if (weights.size() < 3 * entries + 1) weights.resize(3 * entries + 1);
    if (steps.size() < 5 * entries) steps.resize(5 * entries);
    packs_.push_back({weights.data(), steps.data(), 0, 0.0, {0, 0, 0}});
  }
  rgb_entries_.clear();
  // The state of the segment packed last is in locals (registers: most texels are touched by
  // one material, whose dense sum is the texel's only one), the others' in packs_.
  size_t s_cur = 0;
  int32_t group_cur = groups_.empty() ? kUntouched : groups_[0];
  uint8_t* out = packs_.empty() ? nullptr : packs_[0].out;
  uint8_t* steps = packs_.empty() ? nullptr : packs_[0].steps;
  uint32_t last = 0;
  double carry = 0;
  // The value (kApply): as ApplyTransport sums it, the current segment's sums in locals.
  // (r, g in one vector register: the same products and sums as three scalars.)
  using Double2 = double __attribute__((vector_size(16)));
  using Float2 = float __attribute__((vector_size(8)));
  Double2 acc01 = {0, 0};
  double acc2 = 0;
  double h[3] = {0, 0, 0};
  auto select = [&](int32_t group) {
    packs_[s_cur] = {out, steps, last, carry, {acc01[0], acc01[1], acc2}};
    s_cur = static_cast<size_t>(group_segment_[group]);
    group_cur = group;
    const Pack& p = packs_[s_cur];
    out = p.out;
    last = p.last;
    steps = p.steps;
    carry = p.carry;
    acc01 = Double2{p.acc[0], p.acc[1]};
    acc2 = p.acc[2];
  };
  auto put = [&](uint32_t texel, double sum) __attribute__((always_inline)) {
    if (!(sum > 0.0)) return;  // a tap that weighs nothing (sums are >= 0)
    const double target = sum + carry;
    if (!(target < 2.0)) [[unlikely]]  // weights sum to 1 (Weight23 packs those below 2)
      RAD_CHECK_LT(target, 2.0);
    const double kept = transport_words::Truncate(target);
    carry = target - kept;
    if (kept == 0.0) [[unlikely]]
      return;  // below 2^-62: carried on
    const uint32_t step = texel - last;
    const uint32_t weight = transport_words::Weight23(kept);
    // Little-endian 4-byte stores; a weight's fourth byte is the next weight's first.
    auto store = [](uint8_t* at, uint32_t v) {
      const uint8_t b[4] = {static_cast<uint8_t>(v), static_cast<uint8_t>(v >> 8),
                            static_cast<uint8_t>(v >> 16), static_cast<uint8_t>(v >> 24)};
      std::memcpy(at, b, 4);
    };
    if (step == 1) [[likely]] {
      store(out, weight | transport_words::kNext);
    } else {
      store(out, weight);
      if (step >= 2 && step <= 255) {
        *steps++ = static_cast<uint8_t>(step);
      } else {
        *steps = 0;
        store(steps + 1, texel);
        steps += 5;
      }
    }
    out += 3;
    last = texel;
    if constexpr (kApply) {
      // kept is the weight ApplyTransport decodes (17 mantissa bits: a float exactly).
      const vec3& t = lightmap->texels[texel];
      Float2 rg;
      std::memcpy(&rg, &t.r, sizeof rg);
      acc01 += kept * __builtin_convertvector(rg, Double2);
      acc2 += kept * t.b;
    }
  };
  // The walk also clears the touched texels' sums and bits (what Clear() would walk them for).
  TakeTouched([&](uint32_t texel) __attribute__((always_inline)) {
    if (dense_ && first_group_[texel] != kUntouched) {
      if (first_group_[texel] != group_cur) [[unlikely]]
        select(first_group_[texel]);
      put(texel, first_acc_[texel]);
    }
    for (int32_t k = slot_[texel]; k >= 0; k = keys_[k].next) {
      const Key& key = keys_[k];
      if (key.group >= 0) {
        if (key.group != group_cur) select(key.group);
        put(texel, acc_[key.acc]);
        continue;
      }
      const dvec3& sum = rgb_acc_[key.acc];
      if (sum == dvec3(0.0)) continue;  // taps that weigh nothing
      TransportRgbEntry& e = rgb_entries_.emplace_back();
      e.texel = texel;
      for (int c = 0; c < 3; ++c) e.weight[c] = static_cast<float>(sum[c]);
      ++segments_[0].count;
      if constexpr (kApply) {  // the rgb segment comes first: straight into h
        const vec3& t = lightmap->texels[texel];
        for (int c = 0; c < 3; ++c) h[c] += static_cast<double>(e.weight[c]) * t[c];
      }
    }
  });
  if (!packs_.empty()) packs_[s_cur] = {out, steps, last, carry, {acc01[0], acc01[1], acc2}};
  packed_.clear();
  for (size_t s = 0; s < groups_.size(); ++s) {
    const uint8_t* weights_at = group_weights_[s].data();
    const uint8_t* steps_at = group_steps_[s].data();
    const auto weight_bytes = static_cast<size_t>(packs_[s].out - weights_at);
    const auto step_bytes = static_cast<size_t>(packs_[s].steps - steps_at);
    RAD_CHECK_LT(weight_bytes, group_weights_[s].size());
    RAD_CHECK_LE(step_bytes, group_steps_[s].size());
    packed_.insert(packed_.end(), weights_at, weights_at + weight_bytes);
    packed_.insert(packed_.end(), steps_at, steps_at + step_bytes);
    segments_[first_scalar + s].count = static_cast<uint32_t>(weight_bytes / 3);
  }
  // The final 0: transport_words::Reader loads 4 bytes at a weight.
  if (!packed_.empty()) packed_.push_back(0);
  // Segments whose every entry weighed nothing.
  segments_.erase(std::remove_if(segments_.begin(), segments_.end(),
                                 [](const TransportSegment& x) { return x.count == 0; }),
                  segments_.end());
  // Emitters by material.
  std::sort(emitter_sums_.begin(), emitter_sums_.end(),
            [](const EmitterSums& a, const EmitterSums& b) { return a.material < b.material; });
  emitters_.clear();
  for (size_t i = 0; i < emitter_sums_.size(); ++i) {
    const EmitterSums& e = emitter_sums_[i];
    emitter_slot_[e.material] = static_cast<int32_t>(i);
    emitters_.push_back({static_cast<uint32_t>(e.material), static_cast<float>(e.form_factor),
                         static_cast<float>(e.visible), static_cast<float>(e.unoccluded)});
  }
  TransportRowView v;
  v.segments = segments_.data();
  v.segment_count = static_cast<uint32_t>(segments_.size());
  v.packed = packed_.data();
  v.packed_bytes = static_cast<uint32_t>(packed_.size());
  v.rgb_entries = rgb_entries_.data();
  v.emitters = emitters_.data();
  v.emitter_count = static_cast<uint32_t>(emitters_.size());
  v.backface = static_cast<float>(backface_);
  v.sky = vec3(sky_);
  if constexpr (kApply) {
    // The scalar segments in order (groups_ sorted; one whose entries all weighed nothing,
    // dropped from the row, adds kd x 0).
    for (size_t s = 0; s < groups_.size(); ++s) {
      const vec3& kd = m->kd[groups_[s]];
      for (int c = 0; c < 3; ++c) h[c] += static_cast<double>(kd[c]) * packs_[s].acc[c];
    }
    *value = RowValue(h, v, *m);
  }
  return v;
}

void TransportRowBuilder::FinishInto(TransportRow* row, const Lightmap* lightmap,
                                     const TransportMaterials* m, GatherValue* value) {
  RAD_CHECK((lightmap == nullptr) == (value == nullptr) && (m == nullptr) == (value == nullptr));
  const TransportRowView v = lightmap ? Finish(*lightmap, *m, value) : Finish();
  // The row takes the arrays; the builder takes the row's old ones (their capacity, for the
  // next Finish: the same row structs come back batch after batch).
  std::swap(row->segments, segments_);
  std::swap(row->packed, packed_);
  std::swap(row->rgb_entries, rgb_entries_);
  std::swap(row->emitters, emitters_);
  row->backface = v.backface;
  row->sky = v.sky;
}

namespace {

// Entries of a row's scalar and rgb segments.
void CountEntries(const TransportRowView& row, size_t* scalar, size_t* rgb) {
  *scalar = *rgb = 0;
  for (uint32_t s = 0; s < row.segment_count; ++s)
    (row.segments[s].rgb() ? *rgb : *scalar) += row.segments[s].count;
}

}  // namespace

TransportMaterials TransportMaterials::Of(const Scene& scene) {
  TransportMaterials m;
  for (const Material& mat : scene.materials) {
    m.kd.push_back(mat.kd);
    m.ke.push_back(mat.ke);
  }
  m.sky = scene.environment.Factor();
  return m;
}

TransportRow TransportRow::CopyOf(const TransportRowView& v) {
  size_t scalar = 0, rgb = 0;
  CountEntries(v, &scalar, &rgb);
  TransportRow r;
  r.segments.assign(v.segments, v.segments + v.segment_count);
  r.packed.assign(v.packed, v.packed + v.packed_bytes);
  r.rgb_entries.assign(v.rgb_entries, v.rgb_entries + rgb);
  r.emitters.assign(v.emitters, v.emitters + v.emitter_count);
  r.backface = v.backface;
  r.sky = v.sky;
  return r;
}

TransportRowView TransportRow::view() const {
  return {segments.data(),
          static_cast<uint32_t>(segments.size()),
          packed.data(),
          static_cast<uint32_t>(packed.size()),
          rgb_entries.data(),
          emitters.data(),
          static_cast<uint32_t>(emitters.size()),
          backface,
          sky};
}

vec3 TransportDirect(const TransportRowView& row, const TransportMaterials& m) {
  double a[3] = {0, 0, 0}, v[3] = {0, 0, 0}, u[3] = {0, 0, 0};
  for (uint32_t i = 0; i < row.emitter_count; ++i) {
    const TransportEmitter& e = row.emitters[i];
    const vec3& ke = m.ke[e.material];
    for (int c = 0; c < 3; ++c) {
      const double k = ke[c];
      a[c] += k * e.form_factor;
      v[c] += k * e.visible;
      u[c] += k * e.unoccluded;
    }
  }
  vec3 out;
  for (int c = 0; c < 3; ++c) out[c] = static_cast<float>(u[c] > 0 ? a[c] * (v[c] / u[c]) : v[c]);
  return out;
}

GatherValue ApplyTransport(const TransportRowView& row, const Lightmap& lm,
                           const TransportMaterials& m) {
  // Double accumulation in the row's fixed order: the same bits wherever it runs.
  double h[3] = {0, 0, 0};
  const uint8_t* p = row.packed;
  const TransportRgbEntry* r = row.rgb_entries;
  for (uint32_t s = 0; s < row.segment_count; ++s) {
    const TransportSegment& seg = row.segments[s];
    if (seg.rgb()) {
      for (uint32_t k = 0; k < seg.count; ++k, ++r) {
        const vec3& t = lm.texels[r->texel];
        for (int c = 0; c < 3; ++c) h[c] += static_cast<double>(r->weight[c]) * t[c];
      }
      continue;
    }
    double acc[3] = {0, 0, 0};
    transport_words::Reader entries(p, seg.count);
    for (uint32_t k = 0; k < seg.count; ++k) {
      const double weight = entries.Next();
      const vec3& t = lm.texels[entries.texel()];
      acc[0] += weight * t.r;
      acc[1] += weight * t.g;
      acc[2] += weight * t.b;
    }
    p = entries.end();
    const vec3& kd = m.kd[seg.material];
    for (int c = 0; c < 3; ++c) h[c] += static_cast<double>(kd[c]) * acc[c];
  }
  return RowValue(h, row, m);
}

template <typename T>
T* TransportStore::Arena<T>::Reserve(size_t n, WarmBlocks* warm) {
  constexpr size_t kBlock = kBlockBytes / sizeof(T);
  static_assert(std::is_trivially_copyable_v<T>);
  if (n == 0) return nullptr;
  if (blocks.empty() || used + n > size) {
    size = std::max(kBlock, n);
    blocks.push_back(warm && n <= kBlock ? warm->Take() : AllocateLarge(size * sizeof(T)));
    used = 0;
  }
  T* dst = reinterpret_cast<T*>(blocks.back().get()) + used;
  used += n;
  return dst;
}

TransportStore::TransportStore(size_t texels, int64_t budget_bytes, TransportMaterials materials)
    : index_(texels, -1), materials_(std::move(materials)), budget_(budget_bytes) {
  warm_ = std::make_unique<WarmBlocks>(kBlockBytes, 0);
  RAD_CHECK_EQ(materials_.kd.size(), materials_.ke.size());
  index_bytes_ = bytes_ = static_cast<int64_t>(texels * sizeof(int32_t));
}

TransportStore::~TransportStore() = default;

void TransportStore::ExpectRows(int64_t rows) {
  constexpr auto block = static_cast<int64_t>(kBlockBytes);
  // Bytes a row took so far (a block before the first).
  const int64_t per_row = row_count_ > 0 ? (bytes_ - index_bytes_) / row_count_ : block;
  const int64_t bytes = std::min(rows * per_row, budget_ - bytes_);
  warm_->SetAhead(static_cast<int>(std::clamp<int64_t>((bytes + block - 1) / block, 0, 2)));
}

void TransportStore::SetMaterials(TransportMaterials materials) {
  RAD_CHECK_EQ(materials.kd.size(), materials_.kd.size());
  RAD_CHECK_EQ(materials.ke.size(), materials_.ke.size());
  materials_ = std::move(materials);
}

int64_t TransportStore::RowBytes(const TransportRowView& row) {
  size_t scalar = 0, rgb = 0;
  CountEntries(row, &scalar, &rgb);
  return static_cast<int64_t>(row.segment_count * sizeof(TransportSegment) + row.packed_bytes +
                              rgb * sizeof(TransportRgbEntry) +
                              row.emitter_count * sizeof(TransportEmitter));
}

bool TransportStore::Add(uint32_t id, const TransportRowView& row) {
  if (!Reserve(id, row)) return false;
  Fill(id, row);
  return true;
}

bool TransportStore::Reserve(uint32_t id, const TransportRowView& row) {
  RAD_CHECK_LT(id, index_.size());
  RAD_CHECK(!Has(id));
  const int64_t cost = RowBytes(row) + static_cast<int64_t>(sizeof(Row));
  if (bytes_ + cost > budget_) return false;
  size_t scalar = 0, rgb = 0;
  CountEntries(row, &scalar, &rgb);
  index_[id] = static_cast<int32_t>(rows_.size());
  Row& r = rows_.emplace_back();
  r.segments = segments_.Reserve(row.segment_count, nullptr);
  r.segment_count = row.segment_count;
  r.packed = packed_.Reserve(row.packed_bytes, warm_.get());
  r.packed_bytes = row.packed_bytes;
  r.rgb_entries = rgb_entries_.Reserve(rgb, warm_.get());
  r.emitters = emitters_.Reserve(row.emitter_count, nullptr);
  r.emitter_count = row.emitter_count;
  r.backface = row.backface;
  r.sky = row.sky;
  bytes_ += cost;
  entry_count_ += static_cast<int64_t>(scalar + rgb);
  ++row_count_;
  return true;
}

void TransportStore::Fill(uint32_t id, const TransportRowView& row) {
  RAD_CHECK(Has(id));
  const Row& r = rows_[index_[id]];
  RAD_CHECK_EQ(r.segment_count, row.segment_count);
  RAD_CHECK_EQ(r.emitter_count, row.emitter_count);
  RAD_CHECK_EQ(r.packed_bytes, row.packed_bytes);
  size_t scalar = 0, rgb = 0;
  CountEntries(row, &scalar, &rgb);
  auto copy = [](auto* dst, const auto* src, size_t n) {
    if (n) std::memcpy(dst, src, n * sizeof(*src));
  };
  copy(r.segments, row.segments, row.segment_count);
  copy(r.packed, row.packed, row.packed_bytes);
  copy(r.rgb_entries, row.rgb_entries, rgb);
  copy(r.emitters, row.emitters, row.emitter_count);
}

GatherValue TransportStore::Apply(uint32_t id, const Lightmap& lm) const {
  RAD_CHECK(Has(id));
  const Row& r = rows_[index_[id]];
  return ApplyTransport(r.view(), lm, materials_);
}

std::string TransportKey(const Scene& scene, const Atlas& atlas, const BakeSettings& bake) {
  Sha256 h;
  auto put = [&h](const void* data, size_t n) { h.Update(data, n); };
  auto put_i64 = [&put](int64_t v) { put(&v, sizeof v); };
  auto put_vector = [&](const auto& v) {
    put_i64(static_cast<int64_t>(v.size()));
    if (!v.empty()) put(v.data(), v.size() * sizeof(v[0]));
  };
  const std::string version = std::string("rad transport 1\n") + RAD_VERSION + "\n" + GitCommit();
  put(version.data(), version.size());
  put_i64(bake.hemicube_resolution);
  put(&bake.lod_pixels, sizeof bake.lod_pixels);  // what the hemicubes draw
  put_vector(scene.positions);
  put_vector(scene.normals);
  put_vector(scene.uv0);
  put_vector(scene.uv1);
  put_vector(scene.material);
  put_i64(atlas.page_width);
  put_i64(atlas.page_height);
  put_i64(atlas.page_count);
  static_assert(sizeof(Texel) == 56, "Texel has no padding: hashed as bytes");
  put_vector(atlas.texels);
  put_vector(atlas.uv1);
  put_vector(atlas.triangle_page);
  put_i64(static_cast<int64_t>(scene.materials.size()));
  for (const Material& m : scene.materials) {
    const uint8_t flags[4] = {m.Emissive(), m.kd == vec3(0.0f), m.kd_texture >= 0, m.double_sided};
    put(flags, sizeof flags);
    // An alpha mask decides what the hemicubes see through.
    const float mask[2] = {m.alpha_cutoff, m.alpha_factor};
    put(mask, sizeof mask);
    if (m.Masked() && m.alpha_texture >= 0) put_vector(scene.textures[m.alpha_texture].alpha);
    if (m.kd_texture < 0) continue;
    const Texture& t = scene.textures[m.kd_texture];
    put(&m.kd, sizeof m.kd);
    put_i64(t.width);
    put_i64(t.height);
    put_vector(t.texels);
  }
  // A map's texels are in the rows' sky sums; a uniform sky's radiance is not (factor only).
  const Environment& env = scene.environment;
  const bool map = env.kind == Environment::Kind::kMap && env.map != nullptr;
  put_i64(map ? 1 : 0);
  if (map) {
    put_i64(env.map->width);
    put_i64(env.map->height);
    put_vector(env.map->texels);
  }
  return h.HexDigest();
}

}  // namespace rad
