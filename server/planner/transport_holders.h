// Which baker holds the transport rows of which atlas texels, by transport key
// (core/bake/transport.h), kept across jobs: a bake whose key equals an earlier bake's (same
// geometry, atlas and gather settings; other Kd or Ke) gives each gather task the baker that
// gathered most of its texels as preferred worker, and that baker relights its rows instead
// of rendering (docs/baker.md, "Relight"). Soft state: lost on a restart, which costs
// captures, never values. Holds the newest kMaxKeys keys. Thread-safe.
#pragma once

#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace rad {

// Per atlas texel, the worker that last gathered it.
class TexelHolders {
 public:
  // The worker holding `texel`'s row, or nullptr when none is known.
  const std::string* At(uint32_t texel) const {
    if (texel >= by_texel_.size() || by_texel_[texel] == 0) return nullptr;
    return &workers_[by_texel_[texel] - 1];
  }
  void Set(uint32_t texel, const std::string& worker);
  std::string job;  // the bake that last gathered with these rows

 private:
  std::vector<uint16_t> by_texel_;  // 1 + index into workers_, 0: none
  std::vector<std::string> workers_;
};

class TransportHolders {
 public:
  static constexpr size_t kMaxKeys = 8;
  // The holders recorded under `key`, if any.
  std::optional<TexelHolders> Find(const std::string& key) const;
  // Records (replaces) the holders of `key`, forgetting the oldest key beyond kMaxKeys.
  void Put(const std::string& key, TexelHolders holders);

 private:
  mutable std::mutex mu_;
  std::deque<std::pair<std::string, TexelHolders>> entries_;  // oldest first
};

}  // namespace rad
