#include "core/bake/atlas.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <unordered_map>

#include "absl/strings/str_cat.h"
#include "core/util/check.h"

namespace rad {
namespace {

using glm::dvec2;

struct ChartBuild {
  std::vector<uint32_t> triangles;
  std::vector<std::array<dvec2, 3>> coords;  // texel-space corner positions
  dvec2 lo{1e300}, hi{-1e300};
  int width = 0, height = 0;  // padded size in texels
};

// Welds corners with bit-identical positions, so charts grow over shared edges.
std::vector<uint32_t> WeldCorners(const Scene& scene) {
  struct Key {
    uint32_t v[3];
    bool operator==(const Key& o) const { return std::memcmp(v, o.v, sizeof(v)) == 0; }
  };
  struct Hash {
    size_t operator()(const Key& k) const {
      return (static_cast<size_t>(k.v[0]) * 73856093u) ^ (static_cast<size_t>(k.v[1]) * 19349663u) ^
             (static_cast<size_t>(k.v[2]) * 83492791u);
    }
  };
  std::unordered_map<Key, uint32_t, Hash> ids;
  std::vector<uint32_t> out(scene.positions.size());
  for (size_t i = 0; i < scene.positions.size(); ++i) {
    Key k;
    std::memcpy(k.v, &scene.positions[i], sizeof(k.v));
    auto [it, inserted] = ids.emplace(k, static_cast<uint32_t>(ids.size()));
    out[i] = it->second;
  }
  return out;
}

}  // namespace

double ClipSquareTriangle(double x, double y, const dvec2& a, const dvec2& b, const dvec2& c,
                          dvec2* centroid) {
  // Sutherland-Hodgman: clip the square by the triangle's three edge half-planes.
  std::array<dvec2, 16> poly{dvec2(x, y), dvec2(x + 1, y), dvec2(x + 1, y + 1), dvec2(x, y + 1)};
  std::array<dvec2, 16> next;
  int n = 4;
  const double orient = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
  const dvec2 tri[3] = {a, b, c};
  for (int e = 0; e < 3 && n > 0; ++e) {
    const dvec2 p = tri[e], q = tri[(e + 1) % 3];
    auto side = [&](const dvec2& v) {
      return ((q.x - p.x) * (v.y - p.y) - (q.y - p.y) * (v.x - p.x)) * (orient >= 0 ? 1.0 : -1.0);
    };
    int m = 0;
    for (int i = 0; i < n; ++i) {
      const dvec2 u = poly[i], v = poly[(i + 1) % n];
      const double su = side(u), sv = side(v);
      if (su >= 0) next[m++] = u;
      if ((su >= 0) != (sv >= 0)) next[m++] = u + (v - u) * (su / (su - sv));
    }
    n = m;
    poly = next;
  }
  double area2 = 0;
  dvec2 cen(0.0);
  for (int i = 0; i < n; ++i) {
    const dvec2 u = poly[i], v = poly[(i + 1) % n];
    const double cr = u.x * v.y - v.x * u.y;
    area2 += cr;
    cen += (u + v) * cr;
  }
  if (std::fabs(area2) < 1e-300) {
    if (centroid) *centroid = dvec2(x + 0.5, y + 0.5);
    return 0.0;
  }
  if (centroid) *centroid = cen / (3.0 * area2);
  return 0.5 * std::fabs(area2);
}

namespace {

// Whether p lies in the triangle abc (edges included), in texel space.
bool InTriangle(const dvec2& p, const dvec2& a, const dvec2& b, const dvec2& c) {
  auto side = [](const dvec2& o, const dvec2& u, const dvec2& v) {
    return (u.x - o.x) * (v.y - o.y) - (u.y - o.y) * (v.x - o.x);
  };
  const double d0 = side(a, b, p), d1 = side(b, c, p), d2 = side(c, a, p);
  return (d0 >= 0 && d1 >= 0 && d2 >= 0) || (d0 <= 0 && d1 <= 0 && d2 <= 0);
}

}  // namespace

absl::StatusOr<Atlas> BuildAtlas(const Scene& scene, const AtlasOptions& options) {
  RAD_CHECK_GT(options.texel_size, 0.0);
  const size_t ntri = scene.TriangleCount();
  Atlas atlas;
  atlas.padding = options.padding;
  atlas.texel_size = options.texel_size;
  const int limit = options.max_page_size;
  const bool given_uvs = !scene.uv1.empty();
  std::vector<ChartBuild> charts;

  // 1. Charts: region growing over shared edges among near-coplanar triangles.
  const std::vector<uint32_t> weld = WeldCorners(scene);
  std::unordered_map<uint64_t, std::vector<uint32_t>> edge_tris;
  edge_tris.reserve(ntri * 3);
  auto edge_key = [&](size_t t, int e) {
    uint64_t a = weld[3 * t + e], b = weld[3 * t + (e + 1) % 3];
    if (a > b) std::swap(a, b);
    return (a << 32) | b;
  };
  for (size_t t = 0; t < ntri; ++t)
    for (int e = 0; e < 3; ++e) edge_tris[edge_key(t, e)].push_back(static_cast<uint32_t>(t));
  std::vector<int32_t> chart_of(ntri, -1);
  const double cos_limit = std::cos(options.max_chart_angle_deg * kPi / 180.0);
  for (size_t seed = 0; seed < ntri; ++seed) {
    if (chart_of[seed] >= 0) continue;
    ChartBuild ch;
    const dvec3 n(scene.GeometricNormal(seed));
    vec3 tf, bf;
    OrthonormalBasis(vec3(n), &tf, &bf);
    const dvec3 t(tf), b(bf);
    auto project = [&](size_t tri, std::array<dvec2, 3>* out) {
      for (int k = 0; k < 3; ++k) {
        if (given_uvs) {
          (*out)[k] = dvec2(scene.uv1[3 * tri + k]);  // scaled to texels after sizing the page
        } else {
          const dvec3 p(scene.positions[3 * tri + k]);
          (*out)[k] = dvec2(glm::dot(p, t), glm::dot(p, b)) / options.texel_size;
        }
      }
    };
    const int32_t id = static_cast<int32_t>(charts.size());
    std::vector<uint32_t> queue{static_cast<uint32_t>(seed)};
    chart_of[seed] = id;
    for (size_t qi = 0; qi < queue.size(); ++qi) {
      const uint32_t tri = queue[qi];
      std::array<dvec2, 3> c;
      project(tri, &c);
      dvec2 lo = ch.lo, hi = ch.hi;
      for (const dvec2& v : c) {
        lo = glm::min(lo, v);
        hi = glm::max(hi, v);
      }
      const double w = std::ceil(hi.x) - std::floor(lo.x) + 2 * options.padding;
      const double h = std::ceil(hi.y) - std::floor(lo.y) + 2 * options.padding;
      if (!given_uvs && (w > limit || h > limit)) {
        if (ch.triangles.empty())
          return absl::ResourceExhaustedError(
              absl::StrCat("triangle ", tri, " needs ", w, " x ", h, " texels at bake.texel_size=",
                           options.texel_size, ", over bake.max_page_size=", limit,
                           ": raise bake.texel_size or bake.max_page_size"));
        chart_of[tri] = -1;  // left for a later chart
        continue;
      }
      ch.lo = lo;
      ch.hi = hi;
      ch.triangles.push_back(tri);
      ch.coords.push_back(c);
      for (int e = 0; e < 3; ++e) {
        for (uint32_t nb : edge_tris[edge_key(tri, e)]) {
          if (chart_of[nb] >= 0) continue;
          if (glm::dot(dvec3(scene.GeometricNormal(nb)), n) < cos_limit) continue;
          chart_of[nb] = id;
          queue.push_back(nb);
        }
      }
    }
    charts.push_back(std::move(ch));
  }

  // 2. Packing.
  atlas.uv1.resize(3 * ntri);
  atlas.triangle_page.resize(ntri);
  if (given_uvs) {
    // One page whose size gives about texel_size at the file's UV density.
    double world_area = 0, uv_area = 0;
    for (size_t t = 0; t < ntri; ++t) {
      world_area += scene.Area(t);
      const dvec2 a(scene.uv1[3 * t]), b(scene.uv1[3 * t + 1]), c(scene.uv1[3 * t + 2]);
      uv_area += 0.5 * std::fabs((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x));
    }
    if (!(uv_area > 0))
      return absl::InvalidArgumentError("TEXCOORD_1: all lightmap UV triangles have zero area");
    double size = std::sqrt(world_area / uv_area) / options.texel_size;
    size = std::clamp(std::ceil(size / 4) * 4, 4.0, static_cast<double>(limit));
    atlas.page_width = atlas.page_height = static_cast<int>(size);
    atlas.page_count = 1;
    for (ChartBuild& ch : charts) {
      for (auto& c : ch.coords)
        for (auto& v : c) v *= size;
      atlas.charts.push_back({0, 0, 0, atlas.page_width, atlas.page_height});
    }
  } else {
    uint64_t total = 0;
    for (ChartBuild& ch : charts) {
      ch.width = static_cast<int>(std::ceil(ch.hi.x) - std::floor(ch.lo.x)) + 2 * options.padding;
      ch.height = static_cast<int>(std::ceil(ch.hi.y) - std::floor(ch.lo.y)) + 2 * options.padding;
      ch.width = std::max(ch.width, 1 + 2 * options.padding);
      ch.height = std::max(ch.height, 1 + 2 * options.padding);
      total += static_cast<uint64_t>(ch.width) * ch.height;
    }
    if (total > options.max_texels)
      return absl::ResourceExhaustedError(absl::StrCat(
          "the lightmap needs about ", total, " texels at bake.texel_size=", options.texel_size,
          ", over the limit of ", options.max_texels, ": raise bake.texel_size"));
    // Shelf packing, tallest first, into pages about square.
    std::vector<uint32_t> order(charts.size());
    for (uint32_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
      return charts[a].height != charts[b].height ? charts[a].height > charts[b].height
                                                  : charts[a].width > charts[b].width;
    });
    int shelf_width = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(total)) * 1.05));
    for (const ChartBuild& ch : charts) shelf_width = std::max(shelf_width, ch.width);
    shelf_width = std::min(shelf_width, limit);
    atlas.charts.resize(charts.size());
    int page = 0, x = 0, y = 0, shelf_h = 0, used_w = 0, used_h = 0;
    for (uint32_t ci : order) {
      const ChartBuild& ch = charts[ci];
      if (x + ch.width > shelf_width) {
        y += shelf_h;
        x = 0;
        shelf_h = 0;
      }
      if (y + ch.height > limit) {
        ++page;
        x = y = shelf_h = 0;
      }
      atlas.charts[ci] = {static_cast<uint32_t>(page), x, y, ch.width, ch.height};
      x += ch.width;
      shelf_h = std::max(shelf_h, ch.height);
      used_w = std::max(used_w, x);
      used_h = std::max(used_h, y + ch.height);
    }
    atlas.page_count = page + 1;
    atlas.page_width = (used_w + 3) / 4 * 4;
    atlas.page_height = (used_h + 3) / 4 * 4;
    for (size_t ci = 0; ci < charts.size(); ++ci) {
      ChartBuild& ch = charts[ci];
      const dvec2 shift =
          dvec2(atlas.charts[ci].x0 + options.padding, atlas.charts[ci].y0 + options.padding) -
          glm::floor(ch.lo);
      for (auto& c : ch.coords)
        for (auto& v : c) v += shift;
    }
  }

  // 3. Texels: each owned by the triangle covering most of it; sample at that part's centroid,
  // or at the texel's centre where a triangle of the same chart holds the centre (texels on an
  // edge inside a chart: the bilinear lookup assumes values at texel centres, so a centroid
  // shifted off the centre shows as a seam along the edge wherever the light has a gradient).
  const size_t page_texels = static_cast<size_t>(atlas.page_width) * atlas.page_height;
  struct Best {
    double area = 0, coverage = 0;
    uint32_t tri = 0, chart = 0;
    dvec2 centroid{0.0};
    int claims = 0;
    int64_t centre_tri = -1;  // a triangle holding the texel's centre, of chart centre_chart
    uint32_t centre_chart = 0;
  };
  std::vector<Best> best(page_texels * atlas.page_count);
  for (size_t ci = 0; ci < charts.size(); ++ci) {
    const ChartBuild& ch = charts[ci];
    const uint32_t page = atlas.charts[ci].page;
    for (size_t k = 0; k < ch.triangles.size(); ++k) {
      const uint32_t tri = ch.triangles[k];
      const auto& c = ch.coords[k];
      atlas.triangle_page[tri] = page;
      for (int j = 0; j < 3; ++j)
        atlas.uv1[3 * tri + j] = vec2(c[j].x / atlas.page_width, c[j].y / atlas.page_height);
      const dvec2 lo = glm::min(c[0], glm::min(c[1], c[2])),
                  hi = glm::max(c[0], glm::max(c[1], c[2]));
      const int x0 = std::max(0, static_cast<int>(std::floor(lo.x)));
      const int y0 = std::max(0, static_cast<int>(std::floor(lo.y)));
      const int x1 = std::min(atlas.page_width - 1, static_cast<int>(std::floor(hi.x)));
      const int y1 = std::min(atlas.page_height - 1, static_cast<int>(std::floor(hi.y)));
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          dvec2 cen;
          const double area = ClipSquareTriangle(x, y, c[0], c[1], c[2], &cen);
          if (area <= 0) continue;
          Best& bt = best[page * page_texels + static_cast<size_t>(y) * atlas.page_width + x];
          if (bt.area > 0 && bt.chart != ci) ++bt.claims;
          bt.coverage += area;
          if (area > bt.area) {
            bt.area = area;
            bt.tri = tri;
            bt.chart = static_cast<uint32_t>(ci);
            bt.centroid = cen;
          }
          if (bt.centre_tri < 0 && InTriangle(dvec2(x + 0.5, y + 0.5), c[0], c[1], c[2])) {
            bt.centre_tri = tri;
            bt.centre_chart = static_cast<uint32_t>(ci);
          }
        }
      }
    }
  }
  atlas.texel_at.assign(best.size(), -1);
  for (uint32_t page = 0; page < static_cast<uint32_t>(atlas.page_count); ++page) {
    for (int y = 0; y < atlas.page_height; ++y) {
      for (int x = 0; x < atlas.page_width; ++x) {
        const size_t idx = page * page_texels + static_cast<size_t>(y) * atlas.page_width + x;
        Best& bt = best[idx];
        if (bt.area <= 0) continue;
        if (bt.claims > 0) ++atlas.overlapping_texels;
        if (bt.centre_tri >= 0 && bt.centre_chart == bt.chart) {
          bt.tri = static_cast<uint32_t>(bt.centre_tri);
          bt.centroid = dvec2(x + 0.5, y + 0.5);
        }
        // Barycentrics of the centroid in the owning triangle's texel-space corners.
        const ChartBuild& ch = charts[bt.chart];
        const size_t k =
            std::find(ch.triangles.begin(), ch.triangles.end(), bt.tri) - ch.triangles.begin();
        const auto& c = ch.coords[k];
        const dvec2 e1 = c[1] - c[0], e2 = c[2] - c[0], d = bt.centroid - c[0];
        const double det = e1.x * e2.y - e1.y * e2.x;
        double b1 = (d.x * e2.y - d.y * e2.x) / det, b2 = (e1.x * d.y - e1.y * d.x) / det;
        b1 = std::clamp(b1, 0.0, 1.0);
        b2 = std::clamp(b2, 0.0, 1.0 - b1);
        Texel tx;
        tx.page = page;
        tx.x = x;
        tx.y = y;
        tx.triangle = bt.tri;
        tx.chart = bt.chart;
        const dvec3 p0(scene.positions[3 * bt.tri]), p1(scene.positions[3 * bt.tri + 1]),
            p2(scene.positions[3 * bt.tri + 2]);
        tx.position = vec3(p0 + b1 * (p1 - p0) + b2 * (p2 - p0));
        tx.normal = scene.GeometricNormal(bt.tri);
        tx.b1 = static_cast<float>(b1);
        tx.b2 = static_cast<float>(b2);
        tx.coverage = static_cast<float>(std::min(1.0, bt.coverage));
        atlas.texel_at[idx] = static_cast<int32_t>(atlas.texels.size());
        atlas.texels.push_back(tx);
      }
    }
  }
  if (atlas.overlapping_texels > 0 && !given_uvs) {
    RAD_CHECK_EQ(atlas.overlapping_texels, 0);  // packed charts never overlap
  }
  return atlas;
}

}  // namespace rad
