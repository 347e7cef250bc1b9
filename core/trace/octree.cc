#include "core/trace/octree.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <thread>

#include "core/util/check.h"

// The traversal kernels, baseline x86-64 build (octree_avx2.cc has the AVX2 build).
#define RAD_OCTREE_KERNEL_NS octree_base
#include "core/trace/octree_traverse.inc"
#include "core/util/sysinfo.h"
#undef RAD_OCTREE_KERNEL_NS

namespace rad {

namespace {

// Cost model, in units of one 8-triangle packet test (about the cost of testing a node's 8
// child boxes).
constexpr double kNodeCost = 1.0;
constexpr int kForcedSplitFactor = 8;  // above 8 x max_leaf_triangles always split
double Packets(size_t n) { return static_cast<double>((n + 7) / 8); }

double SurfaceArea(const Aabb& b) {
  if (b.Empty()) return 0;
  const vec3 e = b.hi - b.lo;
  return 2.0 * (static_cast<double>(e.x) * e.y + static_cast<double>(e.y) * e.z +
                static_cast<double>(e.z) * e.x);
}

struct Ref {
  uint32_t id;
  Aabb box;  // bounds of the triangle's part inside the current cell
};

// Sutherland-Hodgman clip of a convex polygon to one axis-aligned half space.
int ClipAxis(const glm::dvec3* in, int n, int axis, double bound, bool keep_below,
             glm::dvec3* out) {
  int m = 0;
  for (int i = 0; i < n; ++i) {
    const glm::dvec3& a = in[i];
    const glm::dvec3& b = in[(i + 1) % n];
    const double da = keep_below ? bound - a[axis] : a[axis] - bound;
    const double db = keep_below ? bound - b[axis] : b[axis] - bound;
    if (da >= 0) out[m++] = a;
    if ((da >= 0) != (db >= 0)) {
      const double s = da / (da - db);
      glm::dvec3 p = a + s * (b - a);
      p[axis] = bound;
      out[m++] = p;
    }
  }
  return m;
}

// Bounds of triangle (a, b, c) clipped to `cell`; empty when they do not overlap.
Aabb ClipTriangleToBox(const vec3& a, const vec3& b, const vec3& c, const Aabb& cell) {
  glm::dvec3 buf0[16] = {glm::dvec3(a), glm::dvec3(b), glm::dvec3(c)};
  glm::dvec3 buf1[16];
  int n = 3;
  glm::dvec3* in = buf0;
  glm::dvec3* out = buf1;
  for (int axis = 0; axis < 3 && n > 0; ++axis) {
    n = ClipAxis(in, n, axis, cell.lo[axis], false, out);
    std::swap(in, out);
    if (n == 0) break;
    n = ClipAxis(in, n, axis, cell.hi[axis], true, out);
    std::swap(in, out);
  }
  Aabb box;
  for (int i = 0; i < n; ++i) box.Extend(vec3(in[i]));
  return box;
}

Aabb Intersection(const Aabb& a, const Aabb& b) {
  Aabb r;
  r.lo = glm::max(a.lo, b.lo);
  r.hi = glm::min(a.hi, b.hi);
  if (r.lo.x > r.hi.x || r.lo.y > r.hi.y || r.lo.z > r.hi.z) return Aabb{};
  return r;
}

Aabb Octant(const Aabb& cell, int i) {
  const vec3 c = cell.Center();
  Aabb o;
  for (int k = 0; k < 3; ++k) {
    const bool upper = (i >> k) & 1;
    o.lo[k] = upper ? c[k] : cell.lo[k];
    o.hi[k] = upper ? cell.hi[k] : c[k];
  }
  return o;
}

// Grows a box by a relative margin so float rounding in the clip never makes it too tight.
Aabb Pad(const Aabb& b, float extent) {
  const vec3 m(extent * 1e-5f);
  return Aabb{b.lo - m - glm::abs(b.lo) * 1e-6f, b.hi + m + glm::abs(b.hi) * 1e-6f};
}

// Where one subtree's nodes go; subtrees built in parallel get their own and are merged.
struct Sink {
  std::vector<Octree::Node> nodes;
  std::vector<Octree::Leaf> leaves;
  std::vector<Octree::LeafTriangle> tris;
  std::vector<Octree::Cell> cells;  // per leaf, in leaf order
  int64_t empty_children = 0;
  int64_t at_max_depth = 0;
};

}  // namespace

class OctreeBuilder {
 public:
  OctreeBuilder(const std::vector<vec3>& p, const OctreeOptions& o) : pos_(p), opt_(o) {}

  // Returns the child code (node index, ~leaf index) within `sink`.
  int32_t BuildCell(std::vector<Ref>& refs, const Aabb& cell, int depth, Sink& sink) const {
    if (static_cast<int>(refs.size()) <= opt_.max_leaf_triangles || depth >= opt_.max_depth)
      return MakeLeaf(refs, cell, depth, sink);
    std::vector<Ref> kids[8];
    Split(refs, cell, kids);
    size_t largest = 0;
    int nonempty = 0;
    for (const auto& k : kids) {
      largest = std::max(largest, k.size());
      nonempty += !k.empty();
    }
    // Every triangle in several octants at once (a fan through one point): no progress.
    if (largest == refs.size() && nonempty > 1) return MakeLeaf(refs, cell, depth, sink);
    // Surface-area cost model: a split pays when testing the 8 child boxes plus the
    // triangles of the children a ray is expected to enter (probability: child box area /
    // parent box area) is cheaper than testing all triangles here. Large triangles that
    // straddle many octants make splits useless and only multiply references.
    if (static_cast<int>(refs.size()) <= kForcedSplitFactor * opt_.max_leaf_triangles) {
      Aabb parent;
      for (const Ref& r : refs) parent.Extend(r.box);
      const double pa = SurfaceArea(parent);
      double split_cost = kNodeCost;
      for (const auto& k : kids) {
        if (k.empty()) continue;
        Aabb b;
        for (const Ref& r : k) b.Extend(r.box);
        split_cost += (pa > 0 ? SurfaceArea(b) / pa : 1.0) * Packets(k.size());
      }
      if (split_cost >= Packets(refs.size())) return MakeLeaf(refs, cell, depth, sink);
    }
    std::vector<Ref>().swap(refs);
    const int32_t index = static_cast<int32_t>(sink.nodes.size());
    sink.nodes.emplace_back();
    for (int i = 0; i < 8; ++i) {
      Aabb tight;
      for (const Ref& r : kids[i]) tight.Extend(r.box);
      int32_t code = Octree::kEmpty;
      if (!kids[i].empty()) code = BuildCell(kids[i], Octant(cell, i), depth + 1, sink);
      SetChild(sink.nodes[index], i, code, tight);
      sink.empty_children += code == Octree::kEmpty;
    }
    return index;
  }

  void Split(const std::vector<Ref>& refs, const Aabb& cell, std::vector<Ref>* kids) const {
    const vec3 c = cell.Center();
    const float extent = cell.hi.x - cell.lo.x;
    if (opt_.straddle == OctreeOptions::Straddle::kCentroid) {
      for (const Ref& r : refs) {
        const vec3 m = r.box.Center();
        kids[(m.x >= c.x ? 1 : 0) | (m.y >= c.y ? 2 : 0) | (m.z >= c.z ? 4 : 0)].push_back(r);
      }
      return;
    }
    for (const Ref& r : refs) {
      int lo_bits[3], hi_bits[3];
      for (int k = 0; k < 3; ++k) {
        lo_bits[k] = r.box.lo[k] < c[k] ? 0 : 1;
        hi_bits[k] = r.box.hi[k] >= c[k] ? 1 : 0;  // on the plane: both sides
      }
      const bool single =
          lo_bits[0] == hi_bits[0] && lo_bits[1] == hi_bits[1] && lo_bits[2] == hi_bits[2];
      for (int z = lo_bits[2]; z <= hi_bits[2]; ++z)
        for (int y = lo_bits[1]; y <= hi_bits[1]; ++y)
          for (int x = lo_bits[0]; x <= hi_bits[0]; ++x) {
            const int i = x | (y << 1) | (z << 2);
            const Aabb oct = Octant(cell, i);
            Aabb part;
            if (single) {
              part = r.box;
            } else {
              const vec3* p = &pos_[3 * static_cast<size_t>(r.id)];
              part = ClipTriangleToBox(p[0], p[1], p[2], oct);
              if (part.Empty()) continue;
              part = Intersection(Pad(part, extent), Pad(oct, extent));
              if (part.Empty()) continue;
            }
            kids[i].push_back(Ref{r.id, part});
          }
    }
  }

  int32_t MakeLeaf(const std::vector<Ref>& refs, const Aabb& cell, int depth, Sink& sink) const {
    const int32_t leaf = static_cast<int32_t>(sink.leaves.size());
    sink.leaves.push_back(
        Octree::Leaf{static_cast<uint32_t>(sink.tris.size()), static_cast<uint32_t>(refs.size())});
    for (size_t i = 0; i < refs.size(); i += 8) {
      Octree::LeafTriangle packet;
      for (int lane = 0; lane < 8; ++lane) {
        const bool used = i + lane < refs.size();
        const uint32_t id = used ? refs[i + lane].id : ~0u;
        packet.id[lane] = id;
        for (int c = 0; c < 3; ++c)
          for (int k = 0; k < 3; ++k)
            packet.v[c][k][lane] = used ? pos_[3 * static_cast<size_t>(id) + c][k]
                                        : std::numeric_limits<float>::quiet_NaN();
      }
      sink.tris.push_back(packet);
    }
    sink.cells.push_back(Octree::Cell{cell, depth, static_cast<int>(refs.size())});
    if (depth >= opt_.max_depth && static_cast<int>(refs.size()) > opt_.max_leaf_triangles)
      ++sink.at_max_depth;
    return ~leaf;
  }

  static void SetChild(Octree::Node& n, int i, int32_t code, const Aabb& box) {
    n.child[i] = code;
    for (int k = 0; k < 3; ++k) {
      n.lo[k][i] = code == Octree::kEmpty ? std::numeric_limits<float>::infinity() : box.lo[k];
      n.hi[k][i] = code == Octree::kEmpty ? -std::numeric_limits<float>::infinity() : box.hi[k];
    }
  }

  // Appends `s` to `dst`, shifting its indices; returns the shifted code of its root.
  static int32_t Merge(Sink& dst, Sink& s, int32_t code) {
    const int32_t node_off = static_cast<int32_t>(dst.nodes.size());
    const int32_t leaf_off = static_cast<int32_t>(dst.leaves.size());
    const uint32_t tri_off = static_cast<uint32_t>(dst.tris.size());
    auto shift = [&](int32_t c) {
      if (c == Octree::kEmpty) return c;
      return c >= 0 ? c + node_off : ~(~c + leaf_off);
    };
    for (Octree::Node n : s.nodes) {
      for (int32_t& c : n.child) c = shift(c);
      dst.nodes.push_back(n);
    }
    for (Octree::Leaf l : s.leaves) {
      l.first += tri_off;
      dst.leaves.push_back(l);
    }
    dst.tris.insert(dst.tris.end(), s.tris.begin(), s.tris.end());
    dst.cells.insert(dst.cells.end(), s.cells.begin(), s.cells.end());  // leaves keep their order
    dst.empty_children += s.empty_children;
    dst.at_max_depth += s.at_max_depth;
    s = Sink{};
    return shift(code);
  }

 private:
  const std::vector<vec3>& pos_;
  OctreeOptions opt_;
};

Octree Octree::Build(const std::vector<vec3>& positions, const OctreeOptions& options,
                     int threads) {
  RAD_CHECK_EQ(positions.size() % 3, 0u);
  RAD_CHECK(options.max_depth >= 0 && options.max_depth <= 24);
  RAD_CHECK(options.max_leaf_triangles >= 1);
  const auto start = std::chrono::steady_clock::now();
  Octree tree;
  const size_t n = positions.size() / 3;
  std::vector<Ref> refs(n);
  for (size_t t = 0; t < n; ++t) {
    Aabb b;
    for (int k = 0; k < 3; ++k) b.Extend(positions[3 * t + k]);
    refs[t] = Ref{static_cast<uint32_t>(t), b};
    tree.root_box_.Extend(b);
  }
  if (n > 0) {
    // Root cube: the bounds' largest extent, centred, slightly enlarged.
    const vec3 c = tree.root_box_.Center();
    const vec3 e = tree.root_box_.hi - tree.root_box_.lo;
    const float half = 0.5f * std::max({e.x, e.y, e.z}) * 1.001f + 1e-30f;
    tree.root_cell_ = Aabb{c - vec3(half), c + vec3(half)};
  }
  OctreeBuilder builder(positions, options);
  Sink main;
  if (n == 0) {
    tree.root_ = kEmpty;
  } else if (static_cast<int>(n) <= options.max_leaf_triangles || options.max_depth == 0) {
    tree.root_ = builder.BuildCell(refs, tree.root_cell_, 0, main);
  } else {
    // Split the root here, build the 8 subtrees in parallel, merge.
    std::vector<Ref> kids[8];
    builder.Split(refs, tree.root_cell_, kids);
    std::vector<Ref>().swap(refs);
    Aabb tight[8];
    for (int i = 0; i < 8; ++i)
      for (const Ref& r : kids[i]) tight[i].Extend(r.box);
    Sink sinks[8];
    int32_t codes[8];
    std::fill(codes, codes + 8, kEmpty);
    const int hw = threads > 0 ? threads : UsableCores();
    std::atomic<int> next{0};
    auto work = [&] {
      for (int i; (i = next.fetch_add(1)) < 8;)
        if (!kids[i].empty())
          codes[i] = builder.BuildCell(kids[i], Octant(tree.root_cell_, i), 1, sinks[i]);
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < std::min(std::max(hw, 1), 8); ++t) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
    main.nodes.emplace_back();
    Node root;
    for (int i = 0; i < 8; ++i) {
      const int32_t code =
          codes[i] == kEmpty ? kEmpty : OctreeBuilder::Merge(main, sinks[i], codes[i]);
      OctreeBuilder::SetChild(root, i, code, tight[i]);
      main.empty_children += code == kEmpty;
    }
    main.nodes[0] = root;
    tree.root_ = 0;
  }
  tree.nodes_ = std::move(main.nodes);
  tree.leaves_ = std::move(main.leaves);
  tree.tris_ = std::move(main.tris);
  tree.cells_ = std::move(main.cells);

  OctreeStats& s = tree.stats_;
  s.triangles = static_cast<int64_t>(n);
  s.inner_nodes = static_cast<int64_t>(tree.nodes_.size());
  s.leaves = static_cast<int64_t>(tree.leaves_.size());
  s.empty_children = main.empty_children;
  s.triangle_refs = 0;
  for (const Leaf& l : tree.leaves_) s.triangle_refs += l.count;
  s.leaves_at_max_depth = main.at_max_depth;
  double depth_sum = 0;
  for (const Cell& cell : tree.cells_) {
    s.max_depth_reached = std::max(s.max_depth_reached, cell.depth);
    s.max_leaf_size = std::max(s.max_leaf_size, cell.triangles);
    depth_sum += cell.depth;
  }
  s.mean_leaf_depth = tree.cells_.empty() ? 0 : depth_sum / static_cast<double>(tree.cells_.size());
  s.memory_bytes = static_cast<int64_t>(tree.nodes_.capacity() * sizeof(Node) +
                                        tree.leaves_.capacity() * sizeof(Leaf) +
                                        tree.tris_.capacity() * sizeof(LeafTriangle));
  s.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return tree;
}

bool Octree::LocateLeaf(const vec3& p, Cell* cell) const {
  Aabb box = root_cell_;
  for (int k = 0; k < 3; ++k)
    if (!(p[k] >= box.lo[k] && p[k] <= box.hi[k])) return false;
  int32_t code = root_;
  int depth = 0;
  while (code >= 0) {
    const vec3 c = box.Center();
    const int i = (p.x >= c.x ? 1 : 0) | (p.y >= c.y ? 2 : 0) | (p.z >= c.z ? 4 : 0);
    code = nodes_[code].child[i];
    box = Octant(box, i);
    ++depth;
  }
  if (code == kEmpty) return false;
  *cell = Cell{box, depth, static_cast<int>(leaves_[~code].count)};
  return true;
}

HitFilter SceneHitFilter(const Scene& scene) {
  return HitFilter{[](const void* s, uint32_t tri, float b1, float b2, bool front) {
                     return static_cast<const Scene*>(s)->SeenAt(tri, b1, b2, front);
                   },
                   &scene};
}

Octree::View Octree::view() const {
  return View{nodes_.data(), leaves_.data(), tris_.data(), root_, root_box_, filter_};
}

namespace octree_avx2 {
bool Supported();
Hit Intersect(const Octree::View& v, const Ray& ray);
bool Occluded(const Octree::View& v, const Ray& ray);
}  // namespace octree_avx2

namespace {
const bool kUseAvx2 = octree_avx2::Supported();
}  // namespace

Hit Octree::Intersect(const Ray& ray) const {
  if (kUseAvx2) return octree_avx2::Intersect(view(), ray);
  return octree_base::Intersect(view(), ray);
}

bool Octree::Occluded(const Ray& ray) const {
  if (kUseAvx2) return octree_avx2::Occluded(view(), ray);
  return octree_base::Occluded(view(), ray);
}

}  // namespace rad
