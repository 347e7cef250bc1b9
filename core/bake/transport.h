// Transport rows (docs/baker.md, "Transport rows"): what a texel's hemicube sees, reduced to
// weights on lightmap texels, so later passes compute the texel's gather without rendering:
//
//   H_new = direct + sum_segments Kd_s * sum_e w_e * H_prev[texel_e]     (per channel)
//
// where H_prev is the previous pass's lightmap (filled and dilated, as the hemicube samples
// it), w_e sums, over the hemicube pixels that see lightmap texel e through the bilinear
// lookup, (normalised delta form factor) x (bilinear weight), and the entries are grouped in
// segments by the untextured material the pixels see, whose Kd multiplies the segment. Pixels
// on textured materials see a different albedo each: their entries carry RGB weights with the
// albedo folded in. `direct` is the direct term (exact emitter form factors x the emitters'
// visibility), recomputed from what the hemicube saw of each emitting material and that
// material's Ke. A row depends only on the geometry, the atlas, the hemicube settings and
// which materials emit, are black or are textured (TransportKey), never on the pass nor on
// Kd and Ke: applying it gives the same bits on any worker, any thread, any sharding, and a
// scene whose untextured Kd or whose Ke changed reuses it (relight). The sky (pixels that see
// no geometry) is the row's `sky`: the sum of weight x the sky's basis in each pixel's
// direction (the map's texel, or 1 for a uniform sky; core/scene/environment.h), which the
// sky's factor (uniform radiance or map scale) multiplies when the row is applied.
// No GL: the GL gatherer (worker/bake/gl_capture.cc) fills the builder from its item buffer.
#pragma once

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "core/bake/atlas.h"
#include "core/bake/lightmap.h"
#include "core/bake/radiosity_solver.h"
#include "core/scene/job_spec.h"
#include "core/scene/scene.h"
#include "core/util/check.h"
#include "core/util/math.h"
#include "core/util/sysinfo.h"
#include "core/util/warm_blocks.h"

namespace rad {

// A scalar segment's entries are packed in bytes, in increasing texel order: first 3 bytes an
// entry, a little-endian 24-bit value each: bit 23 set when its texel follows the previous
// entry's (texel + 1; the first entry's previous is texel 0), bits 22..0 its weight, a float in
// [2^-62, 2) less its sign, its exponent's top bit (0 below 2) and the next (1 at and above
// 2^-62) and its 6 lowest mantissa bits (17 mantissa bits). Then, for each entry without bit 23
// in turn, its texel's distance from the previous entry's in a byte (2..255), or 0 (an escape)
// and the texel in 4 bytes (little-endian). 91% of the demo's entries follow their previous
// one: 3.1 bytes an entry. (The weights at a fixed stride keep a reader's loads independent of
// the steps.) Weights are truncated, and what a truncation leaves out is added to the next
// entry's sum before it is packed: a packed weight is within 2^-17 (7.6e-6) of the larger of
// its own and the previous entry's, and a segment's packed weights sum to its exact sum less
// under 2^-17 of its last one, never more (no energy gained). Entries of weight 0 (bilinear
// taps that weigh nothing, or weights below 2^-62 whose value carries on) are not kept. A
// row's packed bytes end with one byte of 0 after its last segment, so that a reader may load
// 4 bytes at any weight.
namespace transport_words {
constexpr uint32_t kNext = 1u << 23;  // the entry's texel is the previous one's + 1
// The packed bits (22..0) of a weight Truncate kept (2^-62 <= w < 2).
inline uint32_t Weight23(double w) {
  uint64_t bits;
  std::memcpy(&bits, &w, sizeof bits);
  const int exponent = static_cast<int>(bits >> 52) - 1023;  // w in [2^e, 2^(e+1)), e >= -62
  return static_cast<uint32_t>(exponent + 63) << 17 |
         static_cast<uint32_t>((bits >> (52 - 17)) & 0x1ffffu);
}
// w with the mantissa bits a packed weight drops cleared (0 below 2^-62): Weight23 packs it
// exactly.
inline double Truncate(double w) {
  // In vector registers (an and, no round trip through integer ones): this is on the
  // dependency chain of a segment's error diffusion.
  using Bits = uint64_t __attribute__((vector_size(16)));
  using Doubles = double __attribute__((vector_size(16)));
  const Doubles v = {w, 0.0};
  const Bits kept = std::bit_cast<Bits>(v) & Bits{~((uint64_t{1} << (52 - 17)) - 1), 0};
  if (w < 0x1p-62) [[unlikely]]
    return 0.0;
  return std::bit_cast<Doubles>(kept)[0];
}
// The weight of an entry's 24-bit value (bits 22..0 of `value`).
inline float Weight(uint32_t value) {
  const uint32_t bits = ((value << 6) & 0x1fffffc0u) + (64u << 23);
  float w;
  std::memcpy(&w, &bits, sizeof w);
  return w;
}
// Reads a segment's entries in order.
class Reader {
 public:
  Reader(const uint8_t* segment, uint32_t count)
      : weights_(segment), steps_(segment + size_t{3} * count) {}
  // The next entry's weight; texel() is then its texel. (A branch on the step: predicted, the
  // texel does not wait for the step's load; computed without one, applying a row took 1.4x
  // as long.)
  float Next() {
    // 4 bytes (the fourth is the next weight's, a step's or the row's final 0): one load.
    static_assert(std::endian::native == std::endian::little);
    uint32_t v;
    std::memcpy(&v, weights_, sizeof v);
    weights_ += 3;
    if (v & kNext) [[likely]] {
      ++texel_;
    } else if (const uint32_t step = *steps_++; step != 0) {
      texel_ += step;
    } else {  // an escape
      std::memcpy(&texel_, steps_, sizeof texel_);
      steps_ += 4;
    }
    return Weight(v);
  }
  uint32_t texel() const { return texel_; }
  // After the last entry: the segment's end (the next segment's start).
  const uint8_t* end() const { return steps_; }

 private:
  const uint8_t* weights_;
  const uint8_t* steps_;
  uint32_t texel_ = 0;
};
}  // namespace transport_words

struct TransportRgbEntry {  // 16 bytes, for textured albedo
  uint32_t texel = 0;
  float weight[3] = {};
};
struct TransportSegment {  // 8 bytes
  static constexpr uint32_t kRgb = 0xffffffffu;
  // The untextured material whose Kd multiplies the segment's sums; kRgb: the entries are
  // TransportRgbEntry (albedo folded in).
  uint32_t material = kRgb;
  uint32_t count = 0;  // entries
  bool rgb() const { return material == kRgb; }
};
// What a hemicube saw of one emitting material: the direct term for any Ke of it.
struct TransportEmitter {  // 16 bytes
  uint32_t material = 0;
  float form_factor = 0;  // exact unoccluded form factor of its triangles (0: analytic term off)
  float visible = 0;      // normalised hemicube weight of its visible pixels
  float unoccluded = 0;   // the same with the emitters drawn alone (0: not drawn)
};

// The materials a row is applied with: the Kd of each segment, the Ke of each emitter, the
// sky's factor.
struct TransportMaterials {
  std::vector<vec3> kd, ke;  // by material index
  vec3 sky{0.0f};            // Environment::Factor()
  static TransportMaterials Of(const Scene& scene);
};

// A row as built (and as kept, in TransportStore's arenas).
struct TransportRowView {
  const TransportSegment* segments = nullptr;
  uint32_t segment_count = 0;
  const uint8_t* packed = nullptr;  // the scalar segments' entries (transport_words)
  uint32_t packed_bytes = 0;
  const TransportRgbEntry* rgb_entries = nullptr;  // the rgb segments' entries, in order
  const TransportEmitter* emitters = nullptr;      // by material index
  uint32_t emitter_count = 0;
  float backface = 0;  // cosine-weighted fraction of the hemisphere showing back faces
  vec3 sky{0.0f};      // sum over the pixels that see no geometry of weight x sky basis
};

// A row that owns its arrays (rows in flight between building and keeping).
struct TransportRow {
  std::vector<TransportSegment> segments;
  std::vector<uint8_t> packed;
  std::vector<TransportRgbEntry> rgb_entries;
  std::vector<TransportEmitter> emitters;
  float backface = 0;
  vec3 sky{0.0f};
  static TransportRow CopyOf(const TransportRowView& v);
  TransportRowView view() const;
};

// Accumulates one hemicube's samples (in double) into segments of entries, one entry per
// (lightmap texel, material) touched (a bitmap of the texels touched puts them in texel order
// without sorting), and its emitter and back-face sums. Weights are
// normalised delta form factors (the hemicube's weights sum to 1). Reusable: Clear() between
// hemicubes. Not thread-safe.
class TransportRowBuilder {
 public:
  // `dense`: a texel's first material sums in per-texel arrays (12 bytes a lightmap texel,
  // faster); else every sum is keyed (4 bytes a texel). The same rows either way.
  TransportRowBuilder(int lightmap_width, int lightmap_height, int lightmap_pages,
                      bool dense = true);
  void Clear();
  // Where the bilinear lookup of the lightmap at (page, uv) (atlas uv1 convention) lands, as
  // Lightmap::Sample (and GL_LINEAR with GL_CLAMP_TO_EDGE) computes it in float, texel centres
  // at (i + 0.5) / W: x = clamp(u W - 0.5, 0, W - 1), x0 = int(x), fx = x - x0, the same for
  // y. `bits`: the first texel (page H + y0) W + x0 in bits 29..0, kNextColumn where the
  // lookup's second column is x0 + 1 (else x0: the page's last column), kNextRow where its
  // second row is y0 + 1. The capture shader (worker/bake/gl_shaders.h) computes the same
  // corner for each pixel, so the CPU reads it instead.
  struct Corner {
    uint32_t bits;
    float fx, fy;
  };
  static constexpr uint32_t kNextColumn = 1u << 31, kNextRow = 1u << 30;
  static constexpr uint32_t kCornerTexel = kNextRow - 1;
  // The most lightmap texels (pages x W x H) a corner addresses.
  static constexpr uint64_t kMaxTexels = uint64_t{1} << 30;
  Corner Locate(int page, vec2 uv) const { return Locate(grid_, page, uv); }
  // A hemicube pixel whose lookup lands at `corner` (one of this lightmap's), spread over the
  // lookup's 4 texels with Lightmap::Sample's weights. A pixel on untextured material
  // `material` (>= 0): scalar weight `w`.
  void AddSample(const Corner& corner, double w, int material);
  void AddSample(int page, vec2 uv, double w, int material) {
    AddSample(Locate(page, uv), w, material);
  }
  // A textured pixel: RGB weight (albedo folded in).
  void AddRgbSample(const Corner& corner, const dvec3& w);
  void AddRgbSample(int page, vec2 uv, const dvec3& w) { AddRgbSample(Locate(page, uv), w); }
  // A pixel showing a back face.
  void AddBackface(double w) { backface_ += w; }
  // A pixel that sees no geometry: weight x the sky's basis in its direction.
  void AddSky(const dvec3& w) { sky_ += w; }
  // A pixel on emitting material `material`, with the scene drawn (visible) or the emitters
  // alone (unoccluded).
  void AddEmitterPixel(int material, double w, bool unoccluded);
  // The exact unoccluded form factor of the material's emitting triangles.
  void AddFormFactor(int material, double f);
  // The row: rgb segment first (float weights), then scalar segments by material (packed
  // weights), entries in texel order, emitters by material. Valid until the next call on the
  // builder. Empties the texels' sums as it packs them (Clear() before the next hemicube).
  TransportRowView Finish();
  // Finish, and the row's value on `lightmap` with `m`: exactly ApplyTransport(row, lightmap,
  // m) (the same products summed in the same order), but summed as the entries are packed
  // instead of reading the packed row again.
  TransportRowView Finish(const Lightmap& lightmap, const TransportMaterials& m,
                          GatherValue* value);
  // Finish into `row` (the same row as Finish's view, without copying it: the arrays change
  // hands), and where `lightmap` is given its value as Finish(lightmap, m, value).
  void FinishInto(TransportRow* row, const Lightmap* lightmap = nullptr,
                  const TransportMaterials* m = nullptr, GatherValue* value = nullptr);

  // AddSample for a loop over a hemicube's pixels: the lightmap's sizes and the dense sums'
  // arrays in locals (registers; the builder's own members would be reloaded after every
  // store). Those arrays never move: other calls on the builder may come in between, except
  // Clear and Finish (a Samples serves one hemicube, made after its Clear).
  class Samples;

 private:
  // The lightmap's sizes, and as floats for the bilinear lookup.
  struct Grid {
    int width, height, pages;
    uint32_t texels;                    // pages x width x height
    float widthf, heightf, xmax, ymax;  // width, height, width - 1, height - 1
  };

 public:
  class Samples {
   public:
    explicit Samples(TransportRowBuilder* b)
        : b_(b),
          grid_(b->grid_),
          first_group_(b->dense_ ? b->first_group_.data() : nullptr),
          first_acc_(b->first_acc_.data()),
          touched_(b->touched_.data()),
          touched_words_(b->touched_words_.data()) {}
    // As TransportRowBuilder::AddSample. Inline everywhere (it runs once a pixel).
    [[gnu::always_inline]] void Add(const Corner& corner, double w, int material);
    void Add(int page, vec2 uv, double w, int material) {
      Add(Locate(grid_, page, uv), w, material);
    }

   private:
    // The pixels' group from here on: one of the row's scalar segments.
    void Group(int32_t group) {
      if (group == group_) [[likely]]
        return;
      b_->NoteGroup(group);
      group_ = group;
    }
    // A tap: the dense sum of the texel's first group where that is `group` or where this is
    // the texel's first touch, else AddOtherTap (a second group, keyed sums).
    void Tap(uint32_t t, int32_t group, double v) {
      if (first_group_) [[likely]] {
        int32_t& first = first_group_[t];
        if (first == group) [[likely]] {
          first_acc_[t] += v;
          return;
        }
        if (first == kUntouched) {
          first = group;
          first_acc_[t] = v;
          Mark(touched_, touched_words_, t);
          ++b_->group_entries_[group];
          return;
        }
      }
      b_->AddOtherTap(t, group, v);
    }
    // Taps v0 at texel t and v1 at t + 1: both dense sums in one vector add where both
    // texels' first group is `group`, else tap by tap (the same sums in the same order).
    void TapPair(uint32_t t, int32_t group, double v0, double v1) {
      using Double2 = double __attribute__((vector_size(16)));
      if (first_group_) {
        // Both texels' first group in one compare.
        uint64_t g;
        std::memcpy(&g, first_group_ + t, sizeof g);
        const uint64_t both = static_cast<uint32_t>(group) * uint64_t{0x100000001};
        if (g == both) [[likely]] {
          Double2 acc;
          std::memcpy(&acc, first_acc_ + t, sizeof acc);
          acc += Double2{v0, v1};
          std::memcpy(first_acc_ + t, &acc, sizeof acc);
          return;
        }
      }
      Tap(t, group, v0);
      Tap(t + 1, group, v1);
    }
    TransportRowBuilder* b_;
    const Grid grid_;
    int32_t* const first_group_;  // null: keyed sums
    double* const first_acc_;
    uint64_t* const touched_;  // the builder's bitmaps (Mark)
    uint64_t* const touched_words_;
    int32_t group_ = -1;  // Group's
  };

 private:
  // A texel's first scalar group sums in first_group_ / first_acc_ (dense, by texel: the
  // common case, one load and one add a tap); rgb sums and a second group at the same texel
  // (a tap across a chart border) in keys.
  static constexpr int32_t kUntouched = INT32_MIN;
  struct Key {
    uint32_t texel;
    int32_t group;  // -1: rgb
    int32_t next;   // the next key of the same texel, or -1
    uint32_t acc;   // index in acc_ (scalar) or rgb_acc_ (rgb)
  };
  // The key of (texel, group), made on first touch.
  Key& Touch(uint32_t texel, int group);
  // A second group, keyed sums (the taps Samples does not add inline).
  void AddOtherTap(uint32_t texel, int32_t group, double v);
  // Sets the texel's bit, and its word's bit in `words` (touched_ and touched_words_).
  static void Mark(uint64_t* touched, uint64_t* words, uint32_t texel) {
    touched[texel >> 6] |= uint64_t{1} << (texel & 63);
    words[texel >> 12] |= uint64_t{1} << ((texel >> 6) & 63);
  }
  void Mark(uint32_t texel) { Mark(touched_.data(), touched_words_.data(), texel); }
  // Makes `group` (>= 0) one of the row's scalar segments.
  void NoteGroup(int32_t group) {
    if (group == last_group_) return;
    last_group_ = group;
    if (static_cast<size_t>(group) >= group_segment_.size()) {
      group_segment_.resize(group + 1, -1);
      group_entries_.resize(group + 1, 0);
    }
    if (group_segment_[group] < 0) {
      group_segment_[group] = 0;
      groups_.push_back(group);
    }
  }
  // Calls f(texel) for the touched texels in increasing order, then clears the texel: its sums
  // (first_group_, slot_) and its bits (Clear, and Finish as it packs).
  template <typename F>
  [[gnu::always_inline]] inline void TakeTouched(F f);
  // Finish, with the value where kApply.
  template <bool kApply>
  TransportRowView FinishRow(const Lightmap* lightmap, const TransportMaterials* m,
                             GatherValue* value);
  // The texels and weights of a bilinear lookup (Lightmap::Sample's): (x0, y0), (x1, y0),
  // (x0, y1), (x1, y1). `pairs`: x1 = x0 + 1 (not clamped at the page's last column), so taps
  // 0 and 1, and 2 and 3, are adjacent texels.
  struct Lookup {
    uint32_t texel[4];
    double weight[4];
    bool pairs;
  };
  static Corner Locate(const Grid& g, int page, vec2 uv);
  static Lookup Bilinear(const Grid& g, const Corner& c);
  Grid grid_;
  bool dense_;
  std::vector<int32_t> first_group_;  // per lightmap texel (dense only)
  std::vector<double> first_acc_;     // per lightmap texel (dense only)
  std::vector<int32_t> slot_;         // per lightmap texel: its first key, or -1
  // Texels touched: a bit each, and a bit per 64 of those bits that are not all 0.
  std::vector<uint64_t> touched_, touched_words_;
  std::vector<Key> keys_;
  std::vector<double> acc_;              // scalar keys' sums
  std::vector<dvec3> rgb_acc_;           // rgb keys' sums
  std::vector<int32_t> groups_;          // the scalar groups touched
  std::vector<int32_t> group_segment_;   // per group: >= 0 when touched (Finish: its segment)
  std::vector<uint32_t> group_entries_;  // per group: its first sums and keys (its entries at most)
  int32_t last_group_ = -1;
  struct EmitterSums {
    int material;
    double visible, unoccluded, form_factor;
  };
  EmitterSums& Emitter(int material);
  std::vector<int32_t> emitter_slot_;  // per material: its index in emitter_sums_, or -1
  std::vector<EmitterSums> emitter_sums_;
  double backface_ = 0;
  dvec3 sky_{0.0};
  std::vector<TransportEmitter> emitters_;
  std::vector<TransportSegment> segments_;
  // Per scalar segment of the row: its weights and its steps (transport_words).
  std::vector<std::vector<uint8_t>> group_weights_, group_steps_;
  // Per scalar segment (Finish): where its next weight and step go (room for 3 bytes an
  // entry and 1 more, and 5 bytes a step), its last texel, what packing has left out of its
  // weights so far, its sums on the lightmap (Finish with a value).
  struct Pack {
    uint8_t* out = nullptr;
    uint8_t* steps = nullptr;
    uint32_t last = 0;
    double carry = 0;
    double acc[3] = {0, 0, 0};
  };
  std::vector<Pack> packs_;
  std::vector<uint8_t> packed_;
  std::vector<TransportRgbEntry> rgb_entries_;
};

inline TransportRowBuilder::Corner TransportRowBuilder::Locate(const Grid& g, int page, vec2 uv) {
  RAD_CHECK(page >= 0 && page < g.pages);
  const float x = std::clamp(uv.x * g.widthf - 0.5f, 0.0f, g.xmax);
  const float y = std::clamp(uv.y * g.heightf - 0.5f, 0.0f, g.ymax);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const uint32_t t = (static_cast<uint32_t>(page) * g.height + y0) * g.width + x0;
  return {t | (x0 + 1 < g.width ? kNextColumn : 0) | (y0 + 1 < g.height ? kNextRow : 0),
          x - static_cast<float>(x0), y - static_cast<float>(y0)};
}

inline TransportRowBuilder::Lookup TransportRowBuilder::Bilinear(const Grid& g, const Corner& c) {
  const uint32_t t = c.bits & kCornerTexel;
  const uint32_t dx = c.bits >> 31;
  const uint32_t dy = c.bits & kNextRow ? static_cast<uint32_t>(g.width) : 0;
  RAD_CHECK_LT(t + dx + dy, g.texels);  // a corner of this lightmap (the GPU's too)
  const double tx = c.fx, ty = c.fy;
  return {{t, t + dx, t + dy, t + dx + dy},
          {(1 - ty) * (1 - tx), (1 - ty) * tx, ty * (1 - tx), ty * tx},
          dx == 1};
}

inline void TransportRowBuilder::Samples::Add(const Corner& corner, double w, int group) {
  RAD_CHECK_GE(group, 0);
  Group(group);
  const uint32_t t = corner.bits & kCornerTexel;
  if ((corner.bits & (kNextColumn | kNextRow)) == (kNextColumn | kNextRow)) [[likely]] {
    // Bilinear's taps and weights, without its arrays: (t, t + 1) and (t + W, t + W + 1).
    const uint32_t below = t + static_cast<uint32_t>(grid_.width);
    RAD_CHECK_LT(below + 1, grid_.texels);
    const double tx = corner.fx, ty = corner.fy;
    TapPair(t, group, w * ((1 - ty) * (1 - tx)), w * ((1 - ty) * tx));
    TapPair(below, group, w * (ty * (1 - tx)), w * (ty * tx));
    return;
  }
  const Lookup l = Bilinear(grid_, corner);
  if (l.pairs) {
    TapPair(l.texel[0], group, w * l.weight[0], w * l.weight[1]);
    TapPair(l.texel[2], group, w * l.weight[2], w * l.weight[3]);
    return;
  }
  for (int j = 0; j < 4; ++j) Tap(l.texel[j], group, w * l.weight[j]);
}

inline void TransportRowBuilder::AddSample(const Corner& corner, double w, int group) {
  Samples(this).Add(corner, w, group);
}

// The direct term of a row with the emitters' Ke of `m`: per channel, with A, V, U the sums
// of Ke x form factor, x visible and x unoccluded weight over the row's emitters,
// A * V / U where U > 0 (exact form factors x the emitters' visibility), else V (the plain
// hemicube estimate). Sums in double, in the row's order.
vec3 TransportDirect(const TransportRowView& row, const TransportMaterials& m);
// H of a row on `lightmap`: the direct term + the segments (double sums in the row's fixed
// order).
GatherValue ApplyTransport(const TransportRowView& row, const Lightmap& lightmap,
                           const TransportMaterials& m);

// The kept rows of a gatherer, by atlas texel id, within a memory budget, and the materials
// they are applied with. Not thread-safe for Add and SetMaterials; Apply is const and may run
// on any number of threads.
class TransportStore {
 public:
  // `texels`: the atlas's texel count (ids are below it); `budget_bytes`: rows beyond it are
  // not kept (Add returns false).
  TransportStore(size_t texels, int64_t budget_bytes, TransportMaterials materials);
  ~TransportStore();

  // Relight: the kept rows apply with these Kd and Ke from now on (same material count).
  void SetMaterials(TransportMaterials materials);
  const TransportMaterials& materials() const { return materials_; }

  bool Has(uint32_t id) const { return id < index_.size() && index_[id] >= 0; }
  // Keeps the row of texel `id` unless it would exceed the budget.
  bool Add(uint32_t id, const TransportRowView& row);
  // Add in two steps, so that many rows can be copied in on all cores: Reserve (one thread,
  // in the order that decides which rows fit) gives a kept row its place and returns false
  // where Add would; Fill (any thread, once per reserved id, the same row) copies it in.
  // Apply needs the row filled.
  bool Reserve(uint32_t id, const TransportRowView& row);
  void Fill(uint32_t id, const TransportRowView& row);
  GatherValue Apply(uint32_t id, const Lightmap& lightmap) const;
  // About `rows` more rows are coming soon (0: none for now). The store then touches up to
  // two blocks of its row memory ahead of them in idle time (core/util/warm_blocks.h), within
  // the budget, sized by the rows kept so far; told 0 it frees those not used. Rows and
  // values do not depend on it.
  void ExpectRows(int64_t rows);

  int64_t bytes() const { return bytes_; }
  int64_t rows() const { return row_count_; }
  int64_t entries() const { return entry_count_; }
  int64_t budget_bytes() const { return budget_; }
  // Bytes a row costs.
  static int64_t RowBytes(const TransportRowView& row);

 private:
  struct Row {
    TransportSegment* segments = nullptr;  // in the arenas
    uint8_t* packed = nullptr;
    TransportRgbEntry* rgb_entries = nullptr;
    TransportEmitter* emitters = nullptr;
    uint32_t segment_count = 0, packed_bytes = 0, emitter_count = 0;
    float backface = 0;
    vec3 sky{0.0f};
    TransportRowView view() const {
      return {segments, segment_count, packed,   packed_bytes, rgb_entries,
              emitters, emitter_count, backface, sky};
    }
  };
  // Blocks of 16 MiB (or one row's size where larger) that never move (no reallocation
  // copies as rows arrive), uninitialised until copied into, on huge pages where the kernel
  // gives them. The two bulk arenas take their blocks from `warm` (touched ahead in idle time
  // after ExpectRows), the others allocate them.
  template <typename T>
  struct Arena {
    std::vector<std::unique_ptr<std::byte[], FreeDeleter>> blocks;
    size_t used = 0, size = 0;               // in T, of the last block
    T* Reserve(size_t n, WarmBlocks* warm);  // uninitialised room for n (nullptr for 0)
  };
  static constexpr size_t kBlockBytes = size_t{16} << 20;
  std::unique_ptr<WarmBlocks> warm_;  // blocks of kBlockBytes
  std::vector<int32_t> index_;        // per atlas texel: its row in rows_, or -1
  std::vector<Row> rows_;             // kept rows, in the order kept
  Arena<TransportSegment> segments_;
  Arena<uint8_t> packed_;
  Arena<TransportRgbEntry> rgb_entries_;
  Arena<TransportEmitter> emitters_;
  TransportMaterials materials_;
  int64_t budget_, bytes_ = 0, row_count_ = 0, entry_count_ = 0;
  int64_t index_bytes_ = 0;  // of bytes_, the index's
};

// The transport key (hex SHA-256): equal for two bakes exactly when every row one of them
// captures is valid for the other, so a bake may apply rows another bake captured and
// re-solve without rendering (relight). It covers the geometry (positions, normals, texture
// and lightmap coordinates, the material of every triangle), the atlas, the hemicube
// resolution, the materials' count and, per material, whether it emits, whether its Kd is
// black, whether it is textured (a textured material's Kd and texture are in it too: their
// albedo is folded into the row's RGB weights) and its alpha mask and sides, an environment
// map's texels (folded into the
// rows' sky), and the program's version. Not in it: the Kd
// of untextured materials, every Ke, and the settings that change which texels are gathered
// or how often but not what a hemicube sees (tolerance, passes, adaptive sampling, batch
// size, transport memory).
std::string TransportKey(const Scene& scene, const Atlas& atlas, const BakeSettings& bake);

}  // namespace rad
