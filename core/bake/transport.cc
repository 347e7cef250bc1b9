#include "core/bake/transport.h"

#include <algorithm>

#include "core/util/check.h"

namespace rad {

TransportRowBuilder::TransportRowBuilder(int w, int h, int pages)
    : width_(w), height_(h), pages_(pages), slot_(static_cast<size_t>(w) * h * pages, -1) {}

void TransportRowBuilder::Clear() {
  for (uint32_t t : texels_) slot_[t] = -1;
  texels_.clear();
  acc_.clear();
  entries_.clear();
}

void TransportRowBuilder::Add(uint32_t texel, const dvec3& w) {
  int32_t& s = slot_[texel];
  if (s < 0) {
    s = static_cast<int32_t>(texels_.size());
    texels_.push_back(texel);
    acc_.push_back(dvec3(0.0));
  }
  acc_[s] += w;
}

const std::vector<TransportEntry>& TransportRowBuilder::Finish() {
  entries_.resize(texels_.size());
  for (size_t k = 0; k < texels_.size(); ++k) {
    entries_[k].texel = texels_[k];
    for (int c = 0; c < 3; ++c) entries_[k].weight[c] = static_cast<float>(acc_[k][c]);
  }
  return entries_;
}

void TransportRowBuilder::AddSample(int page, vec2 uv, const dvec3& w) {
  RAD_CHECK(page >= 0 && page < pages_);
  // As Lightmap::Sample (and GL_LINEAR with GL_CLAMP_TO_EDGE): texel centres at (i + 0.5) / W.
  const float x = std::clamp(uv.x * width_ - 0.5f, 0.0f, static_cast<float>(width_ - 1));
  const float y = std::clamp(uv.y * height_ - 0.5f, 0.0f, static_cast<float>(height_ - 1));
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const int x1 = std::min(x0 + 1, width_ - 1), y1 = std::min(y0 + 1, height_ - 1);
  const double tx = x - x0, ty = y - y0;
  const uint32_t base = static_cast<uint32_t>(page) * height_;
  auto index = [&](int xx, int yy) { return (base + yy) * width_ + xx; };
  Add(index(x0, y0), w * ((1 - ty) * (1 - tx)));
  Add(index(x1, y0), w * ((1 - ty) * tx));
  Add(index(x0, y1), w * (ty * (1 - tx)));
  Add(index(x1, y1), w * (ty * tx));
}

TransportStore::TransportStore(size_t texels, int64_t budget_bytes)
    : rows_(texels), budget_(budget_bytes) {
  bytes_ = static_cast<int64_t>(texels * sizeof(Row));
}

int64_t TransportStore::RowBytes(size_t n) {
  return static_cast<int64_t>(n * sizeof(TransportEntry));
}

bool TransportStore::Add(uint32_t id, const vec3& constant, float backface,
                         const std::vector<TransportEntry>& entries) {
  RAD_CHECK_LT(id, rows_.size());
  RAD_CHECK(!rows_[id].present);
  const int64_t cost = RowBytes(entries.size());
  if (bytes_ + cost > budget_) return false;
  if (blocks_.empty() || block_used_ + entries.size() > block_size_) {
    block_size_ = std::max(kBlockEntries, entries.size());
    blocks_.push_back(std::make_unique<TransportEntry[]>(block_size_));
    block_used_ = 0;
  }
  TransportEntry* dst = blocks_.back().get() + block_used_;
  std::copy(entries.begin(), entries.end(), dst);
  block_used_ += entries.size();
  Row& r = rows_[id];
  r.entries = dst;
  r.count = static_cast<uint32_t>(entries.size());
  r.present = true;
  r.constant = constant;
  r.backface = backface;
  bytes_ += cost;
  entry_count_ += static_cast<int64_t>(entries.size());
  ++row_count_;
  return true;
}

GatherValue ApplyTransport(const vec3& constant, float backface, const TransportEntry* e, size_t n,
                           const Lightmap& lm) {
  // Double accumulation in the row's fixed order: the same bits wherever it runs.
  double acc[3] = {0, 0, 0};
  for (size_t k = 0; k < n; ++k) {
    const vec3& h = lm.texels[e[k].texel];
    for (int c = 0; c < 3; ++c) acc[c] += static_cast<double>(e[k].weight[c]) * h[c];
  }
  GatherValue v;
  for (int c = 0; c < 3; ++c) v.h[c] = static_cast<float>(acc[c] + constant[c]);
  v.backface = backface;
  return v;
}

GatherValue TransportStore::Apply(uint32_t id, const Lightmap& lm) const {
  RAD_CHECK(Has(id));
  const Row& r = rows_[id];
  return ApplyTransport(r.constant, r.backface, r.entries, r.count, lm);
}

}  // namespace rad
