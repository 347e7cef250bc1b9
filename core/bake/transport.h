// Transport rows (docs/baker.md, "Transport rows"): what a texel's hemicube sees, reduced to
// weights on lightmap texels, so later passes compute the texel's gather without rendering:
//
//   H_new = constant + sum_segments albedo_s * sum_e w_e * H_prev[texel_e]     (per channel)
//
// where H_prev is the previous pass's lightmap (filled and dilated, as the hemicube samples
// it), w_e sums, over the hemicube pixels that see lightmap texel e through the bilinear
// lookup, (normalised delta form factor) x (bilinear weight), and the entries are grouped in
// segments by the albedo the pixels see (an untextured material's Kd). Pixels on textured
// materials see a different albedo each: their entries carry RGB weights with the albedo
// folded in (segment albedo 1). `constant` is the direct term (exact emitter form factors x
// the emitters' visibility), fixed once the hemicube is seen. A row depends only on the scene,
// the atlas and the hemicube settings, never on the pass: applying it gives the same bits on
// any worker, any thread, any sharding.
// No GL: the GL gatherer (worker/bake/gl_gatherer.cc) fills the builder from its item buffer.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "core/bake/lightmap.h"
#include "core/bake/radiosity_solver.h"
#include "core/util/math.h"
#include "core/util/sysinfo.h"

namespace rad {

struct TransportEntry {  // 8 bytes
  uint32_t texel = 0;    // lightmap texel: (page * height + y) * width + x
  float weight = 0;
};
struct TransportRgbEntry {  // 16 bytes, for textured albedo
  uint32_t texel = 0;
  float weight[3] = {};
};
struct TransportSegment {
  float albedo[3] = {1, 1, 1};  // scalar segments: the material's Kd
  uint32_t count = 0;           // entries
  bool rgb = false;             // the entries are TransportRgbEntry (albedo folded in)
};

// A row as built (and as kept, in TransportStore's arenas).
struct TransportRowView {
  const TransportSegment* segments = nullptr;
  uint32_t segment_count = 0;
  const TransportEntry* entries = nullptr;         // the scalar segments' entries, in order
  const TransportRgbEntry* rgb_entries = nullptr;  // the rgb segments' entries, in order
};

// A row that owns its arrays (rows in flight between building and keeping).
struct TransportRow {
  std::vector<TransportSegment> segments;
  std::vector<TransportEntry> entries;
  std::vector<TransportRgbEntry> rgb_entries;
  static TransportRow CopyOf(const TransportRowView& v);
  // Becomes a copy of v, reusing this row's capacity.
  void Assign(const TransportRowView& v);
  TransportRowView view() const;
};

// Accumulates one hemicube's samples (in double) into segments of entries, one entry per
// (lightmap texel, albedo group) touched. Reusable: Clear() between hemicubes. Not
// thread-safe.
class TransportRowBuilder {
 public:
  TransportRowBuilder(int lightmap_width, int lightmap_height, int lightmap_pages);
  void Clear();
  // A hemicube pixel that sees the lightmap at (page, uv) (atlas uv1 convention), spread over
  // the 4 texels of the bilinear lookup (clamped to the page edge, Lightmap::Sample's weights).
  // Untextured material `group` (>= 0) with albedo `kd`: scalar weight `w`.
  void AddSample(int page, vec2 uv, double w, int group, const vec3& kd);
  // A textured pixel: RGB weight (albedo folded in).
  void AddRgbSample(int page, vec2 uv, const dvec3& w);
  // The row, rounded to float: rgb segment first, then scalar segments by group, entries in
  // first-touched order. Valid until the next call on the builder.
  TransportRowView Finish();
  size_t entry_count() const { return entries_.size(); }
  size_t rgb_entry_count() const { return rgb_entries_.size(); }

 private:
  struct Key {
    uint32_t texel;
    int32_t group;  // -1: rgb
    int32_t next;   // the next key of the same texel, or -1
    uint32_t acc;   // index in acc_ (scalar) or rgb_acc_ (rgb)
  };
  // The key of (texel, group), made on first touch.
  Key& Touch(uint32_t texel, int group);
  template <typename F>
  void Bilinear(int page, vec2 uv, F add) const;
  int width_, height_, pages_;
  std::vector<int32_t> slot_;  // per lightmap texel: its first key, or -1
  std::vector<Key> keys_;
  std::vector<double> acc_;     // scalar keys' sums
  std::vector<dvec3> rgb_acc_;  // rgb keys' sums
  std::vector<vec3> group_kd_;  // by group, as first given
  std::vector<TransportSegment> segments_;
  std::vector<TransportEntry> entries_;
  std::vector<TransportRgbEntry> rgb_entries_;
};

// H of a row on `lightmap`: constant + the segments (double sums in the row's fixed order).
GatherValue ApplyTransport(const vec3& constant, float backface, const TransportRowView& row,
                           const Lightmap& lightmap);

// The kept rows of a gatherer, by atlas texel id, within a memory budget. Not thread-safe
// for Add; Apply is const and may run on any number of threads.
class TransportStore {
 public:
  // `texels`: the atlas's texel count (ids are below it); `budget_bytes`: rows beyond it are
  // not kept (Add returns false).
  TransportStore(size_t texels, int64_t budget_bytes);
  ~TransportStore();

  bool Has(uint32_t id) const { return id < index_.size() && index_[id] >= 0; }
  // Keeps the row of texel `id` unless it would exceed the budget.
  bool Add(uint32_t id, const vec3& constant, float backface, const TransportRowView& row);
  // Add in two steps, so that many rows can be copied in on all cores: Reserve (one thread,
  // in the order that decides which rows fit) gives a kept row its place and returns false
  // where Add would; Fill (any thread, once per reserved id, the same row) copies it in.
  // Apply needs the row filled.
  bool Reserve(uint32_t id, const vec3& constant, float backface, const TransportRowView& row);
  void Fill(uint32_t id, const TransportRowView& row);
  GatherValue Apply(uint32_t id, const Lightmap& lightmap) const;

  int64_t bytes() const { return bytes_; }
  int64_t rows() const { return row_count_; }
  int64_t entries() const { return entry_count_; }
  int64_t budget_bytes() const { return budget_; }
  // Bytes a row costs.
  static int64_t RowBytes(const TransportRowView& row);

 private:
  struct Row {
    TransportSegment* segments = nullptr;  // in the arenas
    uint32_t segment_count = 0;
    TransportEntry* entries = nullptr;
    TransportRgbEntry* rgb_entries = nullptr;
    vec3 constant{0.0f};
    float backface = 0;
    TransportRowView view() const { return {segments, segment_count, entries, rgb_entries}; }
  };
  // Blocks that never move (no reallocation copies as rows arrive), uninitialised until
  // copied into, on huge pages where the kernel gives them.
  template <typename T>
  struct Arena {
    std::vector<std::unique_ptr<std::byte[], FreeDeleter>> blocks;
    size_t used = 0, size = 0;  // in T, of the last block
    T* Reserve(size_t n);       // uninitialised room for n (nullptr for 0)
  };
  std::vector<int32_t> index_;  // per atlas texel: its row in rows_, or -1
  std::vector<Row> rows_;       // kept rows, in the order kept
  Arena<TransportSegment> segments_;
  Arena<TransportEntry> entries_;
  Arena<TransportRgbEntry> rgb_entries_;
  int64_t budget_, bytes_ = 0, row_count_ = 0, entry_count_ = 0;
};

}  // namespace rad
