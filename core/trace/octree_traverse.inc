// The octree traversal kernel, included by octree.cc (baseline x86-64: the 8-wide vector
// types become pairs of SSE operations) and by octree_avx2.cc (compiled with -mavx2; chosen
// at run time when the CPU has AVX2 and FMA). Both builds use -ffp-contract=off so they
// give bit-identical results. RAD_OCTREE_KERNEL_NS names the namespace.
#include <immintrin.h>

#include <cstring>

namespace rad::RAD_OCTREE_KERNEL_NS {

namespace {
typedef float v8f __attribute__((vector_size(32)));
typedef int32_t v8i __attribute__((vector_size(32)));

inline v8f Load(const float* p) {
  v8f v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline v8f Splat(float x) { return v8f{x, x, x, x, x, x, x, x}; }
typedef int32_t v4i __attribute__((vector_size(16)));
// Lane sign bits as an integer (bit i = lane i).
inline unsigned MoveMask(v4i m) {
  __m128 f;
  std::memcpy(&f, &m, sizeof f);
  return static_cast<unsigned>(_mm_movemask_ps(f));
}
inline unsigned MoveMask(v8i m) {
#ifdef __AVX__
  __m256 f;
  std::memcpy(&f, &m, sizeof f);
  return static_cast<unsigned>(_mm256_movemask_ps(f));
#else
  v4i lo, hi;
  std::memcpy(&lo, &m, sizeof lo);
  std::memcpy(&hi, reinterpret_cast<const char*>(&m) + sizeof lo, sizeof hi);
  return MoveMask(lo) | (MoveMask(hi) << 4);
#endif
}
inline v8f Min(v8f a, v8f b) { return a < b ? a : b; }
inline v8f Max(v8f a, v8f b) { return a > b ? a : b; }

// A direction component of 0 (or a denormal) would give 0 * Inf = NaN in the slab test:
// replace it by a tiny value of the same sign, whose reciprocal is large but finite.
inline float SafeInverse(float d) {
  return 1.0f / (std::fabs(d) < 1e-30f ? std::copysign(1e-30f, d) : d);
}
// Ize 2013: scaling the far distance by 1 + 2 gamma(3) makes the box test conservative.
constexpr float kRobustFar = 1.0f + 2.0f * (3.0f * 0x1p-24f) / (1.0f - 3.0f * 0x1p-24f);
}  // namespace

template <bool kAnyHit>
bool Traverse(const Octree::View& view, const Ray& ray, Hit* hit) {
  using Node = Octree::Node;
  using Leaf = Octree::Leaf;
  using LeafTriangle = Octree::LeafTriangle;
  const int32_t root_ = view.root;
  const Aabb& root_box_ = view.root_box;
  const Node* nodes_ = view.nodes;
  const Leaf* leaves_ = view.leaves;
  const LeafTriangle* tris_ = view.tris;
  if (root_ == Octree::kEmpty) return false;
  const vec3 inv(SafeInverse(ray.dir.x), SafeInverse(ray.dir.y), SafeInverse(ray.dir.z));
  const WatertightRay wr(ray.dir);
  const vec3 org = ray.origin;
  float best = ray.tmax;
  // Root box.
  float t0 = 0.0f, t1 = best;
  for (int k = 0; k < 3; ++k) {
    float a = (root_box_.lo[k] - org[k]) * inv[k], b = (root_box_.hi[k] - org[k]) * inv[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b * kRobustFar);
  }
  if (!(t0 <= t1)) return false;

  const bool neg[3] = {inv.x < 0, inv.y < 0, inv.z < 0};
  const v8f ox = Splat(org.x), oy = Splat(org.y), oz = Splat(org.z);
  const v8f ix = Splat(inv.x), iy = Splat(inv.y), iz = Splat(inv.z);
  const v8f o4[3] = {Splat(org.x), Splat(org.y), Splat(org.z)};
  struct Entry {
    int32_t code;
    float t;
  };
  Entry stack[8 * 26];
  int sp = 0;
  stack[sp++] = {root_, t0};
  bool found = false;
  // Float offsets of the near and far planes per axis within a Node (lo[3][8], hi[3][8]).
  const int near_at[3] = {(neg[0] ? 24 : 0), (neg[1] ? 24 : 0) + 8, (neg[2] ? 24 : 0) + 16};
  const int far_at[3] = {(neg[0] ? 0 : 24), (neg[1] ? 0 : 24) + 8, (neg[2] ? 0 : 24) + 16};
  Entry e = stack[--sp];
  for (;;) {
    if (e.code >= 0) {
      const float* n = reinterpret_cast<const float*>(&nodes_[e.code]);
      const int32_t* child = nodes_[e.code].child;
      const v8f nx = Load(n + near_at[0]), fx = Load(n + far_at[0]);
      const v8f ny = Load(n + near_at[1]), fy = Load(n + far_at[1]);
      const v8f nz = Load(n + near_at[2]), fz = Load(n + far_at[2]);
      const v8f tn = Max(Max((nx - ox) * ix, (ny - oy) * iy), Max((nz - oz) * iz, Splat(0.0f)));
      const v8f tf = Min(Min((fx - ox) * ix, (fy - oy) * iy), Min((fz - oz) * iz, Splat(best))) *
                     Splat(kRobustFar);
      const v8i mask = tn <= tf;
      // Hit children sorted far to near: the farther ones go on the stack, the nearest is
      // visited next without a round trip through it.
      Entry local[8];
      int m = 0;
      for (unsigned bits = MoveMask(mask); bits != 0; bits &= bits - 1) {
        const int i = __builtin_ctz(bits);
        const float t = tn[i];
        int j = m++;
        while (j > 0 && local[j - 1].t < t) {
          local[j] = local[j - 1];
          --j;
        }
        local[j] = {child[i], t};
      }
      if (m > 0) {
        for (int i = 0; i < m - 1; ++i) stack[sp++] = local[i];
        e = local[m - 1];
        continue;
      }
    } else {
      const Leaf& l = leaves_[~e.code];
      for (uint32_t pk = l.first, end = l.first + (l.count + 7) / 8; pk < end; ++pk) {
        const LeafTriangle& tp = tris_[pk];
        // 8-wide watertight test (core/ray.h, same operations lane by lane).
        const v8f ax = Load(tp.v[0][wr.kx]) - o4[wr.kx], ay = Load(tp.v[0][wr.ky]) - o4[wr.ky],
                  az = Load(tp.v[0][wr.kz]) - o4[wr.kz];
        const v8f bx = Load(tp.v[1][wr.kx]) - o4[wr.kx], by = Load(tp.v[1][wr.ky]) - o4[wr.ky],
                  bz = Load(tp.v[1][wr.kz]) - o4[wr.kz];
        const v8f cx = Load(tp.v[2][wr.kx]) - o4[wr.kx], cy = Load(tp.v[2][wr.ky]) - o4[wr.ky],
                  cz = Load(tp.v[2][wr.kz]) - o4[wr.kz];
        const v8f sx = Splat(wr.sx), sy = Splat(wr.sy), sz = Splat(wr.sz);
        const v8f Ax = ax - sx * az, Ay = ay - sy * az;
        const v8f Bx = bx - sx * bz, By = by - sy * bz;
        const v8f Cx = cx - sx * cz, Cy = cy - sy * cz;
        const v8f u = Cx * By - Cy * Bx, v = Ax * Cy - Ay * Cx, w = Bx * Ay - By * Ax;
        const v8f zero = Splat(0.0f);
        const v8i edge = (u == zero) | (v == zero) | (w == zero);
        const v8i reject =
            ((u < zero) | (v < zero) | (w < zero)) & ((u > zero) | (v > zero) | (w > zero));
        const v8f det = u + v + w;
        const v8f ts = u * (sz * az) + v * (sz * bz) + w * (sz * cz);
        const v8f best4 = Splat(best);
        const v8i pos_ok = (det > zero) & (ts > zero) & (ts <= best4 * det);
        const v8i neg_ok = (det < zero) & (ts < zero) & (ts >= best4 * det);
        const v8i cand = (~reject) & (pos_ok | neg_ok);
        for (unsigned bits = MoveMask(cand | edge); bits != 0; bits &= bits - 1) {
          const int lane = __builtin_ctz(bits);
          if (tp.id[lane] == ~0u) continue;
          // Candidates and edge/vertex cases: the scalar test decides (it carries the
          // double-precision fallback), so results are bit-identical to IntersectTriangle.
          const vec3 p0(tp.v[0][0][lane], tp.v[0][1][lane], tp.v[0][2][lane]);
          const vec3 p1(tp.v[1][0][lane], tp.v[1][1][lane], tp.v[1][2][lane]);
          const vec3 p2(tp.v[2][0][lane], tp.v[2][1][lane], tp.v[2][2][lane]);
          Hit h;
          if (IntersectTriangle(org, wr, p0, p1, p2, best, &h)) {
            if (view.filter.accept != nullptr &&
                !view.filter.accept(view.filter.ctx, tp.id[lane], h.b1, h.b2, h.front))
              continue;
            if constexpr (kAnyHit) return true;
            best = h.t;
            h.triangle = tp.id[lane];
            *hit = h;
            found = true;
          }
        }
      }
    }
    // Next: the nearest entry still closer than the best hit.
    do {
      if (sp == 0) return found;
      e = stack[--sp];
    } while (e.t > best);
  }
}

Hit Intersect(const Octree::View& view, const Ray& ray) {
  Hit h;
  Traverse<false>(view, ray, &h);
  return h;
}

bool Occluded(const Octree::View& view, const Ray& ray) {
  Hit h;
  return Traverse<true>(view, ray, &h);
}

}  // namespace rad::RAD_OCTREE_KERNEL_NS
