// Transport rows (docs/baker.md, "Transport"): what a texel's hemicube sees, reduced to
// weights on lightmap texels, so later passes compute the texel's gather without rendering:
//
//   H_new = constant + sum_e  w_e (RGB) * H_prev[texel_e]      (per channel)
//
// where H_prev is the previous pass's lightmap (filled and dilated, as the hemicube samples
// it), w_e sums, over the hemicube pixels that see lightmap texel e through the bilinear
// lookup, (normalised delta form factor) x (bilinear weight) x (the albedo the pixel sees:
// Kd times its texture, as the hemicube shader samples it), and `constant` is the direct term
// (exact emitter form factors x the emitters' visibility), fixed once the hemicube is seen.
// A row depends only on the scene, the atlas and the hemicube settings, never on the pass:
// applying it gives the same bits on any worker, any thread, any sharding.
// No GL: the GL gatherer (worker/bake/gl_gatherer.cc) fills the builder from its item buffer.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "core/bake/lightmap.h"
#include "core/bake/radiosity_solver.h"
#include "core/util/math.h"

namespace rad {

struct TransportEntry {
  uint32_t texel = 0;    // lightmap texel: (page * height + y) * width + x
  float weight[3] = {};  // RGB
};

// Accumulates one hemicube's samples into entries (one per lightmap texel touched, in the
// order first touched). Reusable: Clear() between hemicubes. Not thread-safe.
class TransportRowBuilder {
 public:
  TransportRowBuilder(int lightmap_width, int lightmap_height, int lightmap_pages);
  void Clear();
  // A hemicube pixel that sees the lightmap at (page, uv) (atlas uv1 convention) with RGB
  // weight `w`: spread over the 4 texels of the bilinear lookup, clamped to the page edge,
  // with the weights Lightmap::Sample uses.
  void AddSample(int page, vec2 uv, const dvec3& w);
  // The row: the accumulated (double) weights rounded to float, in first-touched order.
  const std::vector<TransportEntry>& Finish();

 private:
  void Add(uint32_t texel, const dvec3& w);
  int width_, height_, pages_;
  std::vector<int32_t> slot_;  // per lightmap texel: index in texels_, or -1
  std::vector<uint32_t> texels_;
  std::vector<dvec3> acc_;
  std::vector<TransportEntry> entries_;
};

// The kept rows of a gatherer, by atlas texel id, within a memory budget. Not thread-safe
// for Add; Apply is const and may run on any number of threads.
class TransportStore {
 public:
  // `texels`: the atlas's texel count (ids are below it); `budget_bytes`: rows beyond it are
  // not kept (Add returns false).
  TransportStore(size_t texels, int64_t budget_bytes);

  bool Has(uint32_t id) const { return id < rows_.size() && rows_[id].present; }
  // Keeps the row of texel `id` unless it would exceed the budget. `constant`: the direct
  // term; `backface`: the hemicube's back-face fraction.
  bool Add(uint32_t id, const vec3& constant, float backface,
           const std::vector<TransportEntry>& entries);
  // The gather value of a kept row on `lightmap` (the previous pass).
  GatherValue Apply(uint32_t id, const Lightmap& lightmap) const;

  int64_t bytes() const { return bytes_; }
  int64_t rows() const { return row_count_; }
  int64_t entries() const { return entry_count_; }
  int64_t budget_bytes() const { return budget_; }
  // Bytes a row of `n` entries costs.
  static int64_t RowBytes(size_t n);

 private:
  struct Row {
    const TransportEntry* entries = nullptr;  // in one of blocks_
    uint32_t count = 0;
    bool present = false;
    vec3 constant{0.0f};
    float backface = 0;
  };
  // Entries live in blocks that never move (no reallocation copies as rows arrive).
  static constexpr size_t kBlockEntries = size_t{1} << 20;
  std::vector<Row> rows_;
  std::vector<std::unique_ptr<TransportEntry[]>> blocks_;
  size_t block_used_ = 0, block_size_ = 0;  // of the last block
  int64_t budget_, bytes_ = 0, row_count_ = 0, entry_count_ = 0;
};

// The same formula on an unkept row (a texel re-gathered every pass applies the row it just
// captured, so its value does not depend on whether a row was kept).
GatherValue ApplyTransport(const vec3& constant, float backface, const TransportEntry* entries,
                           size_t n, const Lightmap& lightmap);

}  // namespace rad
