#include "server/planner/transport_holders.h"

#include <algorithm>
#include <limits>

namespace rad {

void TexelHolders::Set(uint32_t texel, const std::string& worker) {
  auto it = std::find(workers_.begin(), workers_.end(), worker);
  if (it == workers_.end()) {
    if (workers_.size() >= std::numeric_limits<uint16_t>::max()) return;  // not recorded
    workers_.push_back(worker);
    it = workers_.end() - 1;
  }
  if (texel >= by_texel_.size()) by_texel_.resize(static_cast<size_t>(texel) + 1, 0);
  by_texel_[texel] = static_cast<uint16_t>(it - workers_.begin() + 1);
}

std::optional<TexelHolders> TransportHolders::Find(const std::string& key) const {
  std::lock_guard<std::mutex> lock(mu_);
  for (const auto& [k, h] : entries_)
    if (k == key) return h;
  return std::nullopt;
}

void TransportHolders::Put(const std::string& key, TexelHolders holders) {
  std::lock_guard<std::mutex> lock(mu_);
  entries_.erase(std::remove_if(entries_.begin(), entries_.end(),
                                [&](const auto& e) { return e.first == key; }),
                 entries_.end());
  entries_.emplace_back(key, std::move(holders));
  while (entries_.size() > kMaxKeys) entries_.pop_front();
}

}  // namespace rad
