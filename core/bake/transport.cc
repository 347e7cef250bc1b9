#include "core/bake/transport.h"

#include <algorithm>
#include <cstring>
#include <type_traits>

#include "core/util/check.h"

namespace rad {

TransportRowBuilder::TransportRowBuilder(int w, int h, int pages)
    : width_(w), height_(h), pages_(pages), slot_(static_cast<size_t>(w) * h * pages, -1) {}

void TransportRowBuilder::Clear() {
  for (const Key& k : keys_) slot_[k.texel] = -1;
  keys_.clear();
  acc_.clear();
  rgb_acc_.clear();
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
  return keys_.back();
}

template <typename F>
void TransportRowBuilder::Bilinear(int page, vec2 uv, F add) const {
  RAD_CHECK(page >= 0 && page < pages_);
  // As Lightmap::Sample (and GL_LINEAR with GL_CLAMP_TO_EDGE): texel centres at (i + 0.5) / W.
  const float x = std::clamp(uv.x * width_ - 0.5f, 0.0f, static_cast<float>(width_ - 1));
  const float y = std::clamp(uv.y * height_ - 0.5f, 0.0f, static_cast<float>(height_ - 1));
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const int x1 = std::min(x0 + 1, width_ - 1), y1 = std::min(y0 + 1, height_ - 1);
  const double tx = x - x0, ty = y - y0;
  const uint32_t base = static_cast<uint32_t>(page) * height_;
  auto index = [&](int xx, int yy) { return (base + yy) * width_ + xx; };
  add(index(x0, y0), (1 - ty) * (1 - tx));
  add(index(x1, y0), (1 - ty) * tx);
  add(index(x0, y1), ty * (1 - tx));
  add(index(x1, y1), ty * tx);
}

void TransportRowBuilder::AddSample(int page, vec2 uv, double w, int group, const vec3& kd) {
  RAD_CHECK_GE(group, 0);
  if (static_cast<size_t>(group) >= group_kd_.size()) group_kd_.resize(group + 1, vec3(-1.0f));
  group_kd_[group] = kd;
  Bilinear(page, uv, [&](uint32_t t, double b) { acc_[Touch(t, group).acc] += w * b; });
}

void TransportRowBuilder::AddRgbSample(int page, vec2 uv, const dvec3& w) {
  Bilinear(page, uv, [&](uint32_t t, double b) { rgb_acc_[Touch(t, -1).acc] += w * b; });
}

TransportRowView TransportRowBuilder::Finish() {
  // Segments by group (rgb = -1 first), entries of a group in first-touched order.
  int max_group = -1;
  for (const Key& k : keys_) max_group = std::max(max_group, k.group);
  std::vector<uint32_t> count(max_group + 2, 0);
  for (const Key& k : keys_) ++count[k.group + 1];
  segments_.clear();
  entries_.clear();
  rgb_entries_.clear();
  std::vector<uint32_t> start(count.size(), 0);
  uint32_t scalar_total = 0;
  for (size_t g = 0; g < count.size(); ++g) {
    if (count[g] == 0) continue;
    TransportSegment s;
    s.count = count[g];
    s.rgb = g == 0;
    if (!s.rgb) {
      for (int c = 0; c < 3; ++c) s.albedo[c] = group_kd_[g - 1][c];
      start[g] = scalar_total;
      scalar_total += count[g];
    }
    segments_.push_back(s);
  }
  entries_.resize(scalar_total);
  rgb_entries_.resize(count[0]);
  uint32_t rgb_next = 0;
  for (size_t i = 0; i < keys_.size(); ++i) {
    const Key& k = keys_[i];
    if (k.group < 0) {
      TransportRgbEntry& e = rgb_entries_[rgb_next++];
      e.texel = k.texel;
      for (int c = 0; c < 3; ++c) e.weight[c] = static_cast<float>(rgb_acc_[k.acc][c]);
    } else {
      TransportEntry& e = entries_[start[k.group + 1]++];
      e.texel = k.texel;
      e.weight = static_cast<float>(acc_[k.acc]);
    }
  }
  TransportRowView v;
  v.segments = segments_.data();
  v.segment_count = static_cast<uint32_t>(segments_.size());
  v.entries = entries_.data();
  v.rgb_entries = rgb_entries_.data();
  return v;
}

TransportRow TransportRow::CopyOf(const TransportRowView& v) {
  TransportRow r;
  r.Assign(v);
  return r;
}

void TransportRow::Assign(const TransportRowView& v) {
  segments.assign(v.segments, v.segments + v.segment_count);
  size_t scalar = 0, rgb = 0;
  for (const TransportSegment& s : segments) (s.rgb ? rgb : scalar) += s.count;
  entries.assign(v.entries, v.entries + scalar);
  rgb_entries.assign(v.rgb_entries, v.rgb_entries + rgb);
}

TransportRowView TransportRow::view() const {
  return {segments.data(), static_cast<uint32_t>(segments.size()), entries.data(),
          rgb_entries.data()};
}

GatherValue ApplyTransport(const vec3& constant, float backface, const TransportRowView& row,
                           const Lightmap& lm) {
  // Double accumulation in the row's fixed order: the same bits wherever it runs.
  double h[3] = {0, 0, 0};
  const TransportEntry* e = row.entries;
  const TransportRgbEntry* r = row.rgb_entries;
  for (uint32_t s = 0; s < row.segment_count; ++s) {
    const TransportSegment& seg = row.segments[s];
    if (seg.rgb) {
      for (uint32_t k = 0; k < seg.count; ++k, ++r) {
        const vec3& t = lm.texels[r->texel];
        for (int c = 0; c < 3; ++c) h[c] += static_cast<double>(r->weight[c]) * t[c];
      }
      continue;
    }
    double acc[3] = {0, 0, 0};
    for (uint32_t k = 0; k < seg.count; ++k, ++e) {
      const vec3& t = lm.texels[e->texel];
      const double w = e->weight;
      acc[0] += w * t.r;
      acc[1] += w * t.g;
      acc[2] += w * t.b;
    }
    for (int c = 0; c < 3; ++c) h[c] += static_cast<double>(seg.albedo[c]) * acc[c];
  }
  GatherValue v;
  for (int c = 0; c < 3; ++c) v.h[c] = static_cast<float>(h[c] + constant[c]);
  v.backface = backface;
  return v;
}

template <typename T>
T* TransportStore::Arena<T>::Reserve(size_t n) {
  constexpr size_t kBlock = (size_t{16} << 20) / sizeof(T);  // 16 MiB blocks
  static_assert(std::is_trivially_copyable_v<T>);
  if (n == 0) return nullptr;
  if (blocks.empty() || used + n > size) {
    size = std::max(kBlock, n);
    blocks.push_back(AllocateLarge(size * sizeof(T)));
    used = 0;
  }
  T* dst = reinterpret_cast<T*>(blocks.back().get()) + used;
  used += n;
  return dst;
}

TransportStore::TransportStore(size_t texels, int64_t budget_bytes)
    : index_(texels, -1), budget_(budget_bytes) {
  bytes_ = static_cast<int64_t>(texels * sizeof(int32_t));
}

TransportStore::~TransportStore() = default;

int64_t TransportStore::RowBytes(const TransportRowView& row) {
  size_t scalar = 0, rgb = 0;
  for (uint32_t s = 0; s < row.segment_count; ++s)
    (row.segments[s].rgb ? rgb : scalar) += row.segments[s].count;
  return static_cast<int64_t>(row.segment_count * sizeof(TransportSegment) +
                              scalar * sizeof(TransportEntry) + rgb * sizeof(TransportRgbEntry));
}

bool TransportStore::Add(uint32_t id, const vec3& constant, float backface,
                         const TransportRowView& row) {
  if (!Reserve(id, constant, backface, row)) return false;
  Fill(id, row);
  return true;
}

bool TransportStore::Reserve(uint32_t id, const vec3& constant, float backface,
                             const TransportRowView& row) {
  RAD_CHECK_LT(id, index_.size());
  RAD_CHECK(!Has(id));
  const int64_t cost = RowBytes(row) + static_cast<int64_t>(sizeof(Row));
  if (bytes_ + cost > budget_) return false;
  size_t scalar = 0, rgb = 0;
  for (uint32_t s = 0; s < row.segment_count; ++s)
    (row.segments[s].rgb ? rgb : scalar) += row.segments[s].count;
  index_[id] = static_cast<int32_t>(rows_.size());
  Row& r = rows_.emplace_back();
  r.segments = segments_.Reserve(row.segment_count);
  r.segment_count = row.segment_count;
  r.entries = entries_.Reserve(scalar);
  r.rgb_entries = rgb_entries_.Reserve(rgb);
  r.constant = constant;
  r.backface = backface;
  bytes_ += cost;
  entry_count_ += static_cast<int64_t>(scalar + rgb);
  ++row_count_;
  return true;
}

void TransportStore::Fill(uint32_t id, const TransportRowView& row) {
  RAD_CHECK(Has(id));
  const Row& r = rows_[index_[id]];
  RAD_CHECK_EQ(r.segment_count, row.segment_count);
  size_t scalar = 0, rgb = 0;
  for (uint32_t s = 0; s < row.segment_count; ++s)
    (row.segments[s].rgb ? rgb : scalar) += row.segments[s].count;
  auto copy = [](auto* dst, const auto* src, size_t n) {
    if (n) std::memcpy(dst, src, n * sizeof(*src));
  };
  copy(r.segments, row.segments, row.segment_count);
  copy(r.entries, row.entries, scalar);
  copy(r.rgb_entries, row.rgb_entries, rgb);
}

GatherValue TransportStore::Apply(uint32_t id, const Lightmap& lm) const {
  RAD_CHECK(Has(id));
  const Row& r = rows_[index_[id]];
  return ApplyTransport(r.constant, r.backface, r.view(), lm);
}

}  // namespace rad
