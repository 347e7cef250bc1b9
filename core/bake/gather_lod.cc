#include "core/bake/gather_lod.h"

#include <meshoptimizer.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <unordered_map>

#include "core/util/check.h"

namespace rad {
namespace {

// What makes two corners one vertex to the simplifier (28 bytes, no padding: compared bytewise).
// Not the lightmap uv: charts of curved surfaces are small (normals within 10 degrees), and
// keeping their seams would keep most edges.
struct WeldKey {
  float pos[3];
  float uv0[2];
  uint32_t page;
  uint32_t material;
};
static_assert(sizeof(WeldKey) == 28);

// The error each node's simplification aims at, relative to the node's extent: so a node is
// drawn coarse once the eye is about kNodeRelativeError / max_slope extents away (at the
// default 0.5 pixel at N = 32, 0.6 extents). Driven by error, not by a triangle count:
// curved parts keep what they need, flat parts collapse to their borders.
constexpr float kNodeRelativeError = 1.0f / 50;

float BoxDistance(const Aabb& b, const vec3& p) {
  return glm::length(glm::max(glm::max(b.lo - p, p - b.hi), vec3(0.0f)));
}

void Visit(const GatherLod& lod, const GatherLod::Node& n, const vec3& eye,
           const HemicubeFace& face, float near, float max_slope, bool cull, HiddenGeometry* hidden,
           LodSelection* out) {
  if (cull && !FaceSeesBox(n.box, eye, face, near)) {
    out->chunks_culled += n.chunk_count;
    return;
  }
  const bool leaf = n.child_count == 0;
  if (leaf || (max_slope > 0 && n.count > 0 && n.error <= max_slope * BoxDistance(n.box, eye))) {
    (leaf ? out->chunks_drawn : out->chunks_coarse) += leaf ? 1 : n.chunk_count;
    for (int g = n.group_first; g < n.group_first + n.group_count; ++g) {
      const CullGeometry::Group& group = lod.cull.groups[g];
      // The hidden test first: memoised over the faces, it spares most box tests.
      if ((hidden != nullptr && hidden->Hidden(g)) ||
          (cull && n.group_count > 1 && !FaceSeesBox(group.box, eye, face, near))) {
        out->triangles_hidden += group.count;
        continue;
      }
      out->triangles += group.count;
      if (!out->ranges.empty() &&
          out->ranges.back().first + out->ranges.back().count == group.first)
        out->ranges.back().count += group.count;
      else
        out->ranges.push_back({group.first, group.count});
    }
    return;
  }
  for (int c = n.child_first; c < n.child_first + n.child_count; ++c)
    Visit(lod, lod.nodes[c], eye, face, near, max_slope, cull, hidden, out);
}

float SegmentDistance(const vec3& p, const vec3& a, const vec3& b) {
  const vec3 ab = b - a;
  const float len2 = glm::dot(ab, ab);
  const float t = len2 > 0 ? std::clamp(glm::dot(p - a, ab) / len2, 0.0f, 1.0f) : 0.0f;
  return glm::length(p - (a + t * ab));
}

// The undirected edges (by position id) used by exactly one triangle of `corners` (indices into
// `pid`), as (lo << 32 | hi).
std::vector<uint64_t> BorderEdges(const uint32_t* corners, size_t n,
                                  const std::vector<uint32_t>& pid) {
  std::unordered_map<uint64_t, int> uses;
  uses.reserve(n);
  for (size_t t = 0; t + 2 < n; t += 3)
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = pid[corners[t + k]], b = pid[corners[t + (k + 1) % 3]];
      if (a != b) ++uses[uint64_t{std::min(a, b)} << 32 | std::max(a, b)];
    }
  std::vector<uint64_t> out;
  for (const auto& [e, count] : uses)
    if (count == 1) out.push_back(e);
  std::sort(out.begin(), out.end());  // deterministic order
  return out;
}

// How far the border of a simplified mesh strays from the border of the full geometry it
// stands for (world units; infinity when they do not correspond): each border edge (a, b) of
// the simplified mesh replaces the full border's chain from a to b (the simplifier moves
// border vertices only along the border), so its distance is the chain's farthest vertex from
// the segment; full border vertices on no chain (a border loop collapsed away) count with their
// distance to the nearest simplified border edge. Where two neighbouring nodes drawn at
// different levels meet, the gap is at most the sum of their deviations.
float BorderDeviation(const uint32_t* full, size_t nfull, const std::vector<uint32_t>& own,
                      const std::vector<uint32_t>& pid, const std::vector<vec3>& ppos) {
  const float kNone = std::numeric_limits<float>::infinity();
  const std::vector<uint64_t> fb = BorderEdges(full, nfull, pid);
  const std::vector<uint64_t> ob = BorderEdges(own.data(), own.size(), pid);
  if (fb.empty()) return ob.empty() ? 0.0f : kNone;
  std::unordered_map<uint32_t, std::vector<uint32_t>> next;
  for (uint64_t e : fb) {
    const uint32_t a = static_cast<uint32_t>(e >> 32), b = static_cast<uint32_t>(e);
    next[a].push_back(b);
    next[b].push_back(a);
  }
  std::unordered_map<uint32_t, uint32_t> from;  // BFS parents
  std::unordered_map<uint32_t, bool> on_chain;
  std::vector<uint32_t> queue;
  float worst = 0;
  for (uint64_t e : ob) {
    const uint32_t a = static_cast<uint32_t>(e >> 32), b = static_cast<uint32_t>(e);
    if (!next.count(a) || !next.count(b)) return kNone;
    from.clear();
    queue.assign(1, a);
    from[a] = a;
    for (size_t q = 0; q < queue.size() && !from.count(b); ++q)
      for (uint32_t v : next[queue[q]])
        if (from.emplace(v, queue[q]).second) queue.push_back(v);
    if (!from.count(b)) return kNone;
    for (uint32_t v = b;; v = from[v]) {
      on_chain[v] = true;
      worst = std::max(worst, SegmentDistance(ppos[v], ppos[a], ppos[b]));
      if (v == a) break;
    }
  }
  for (const auto& [v, unused] : next) {
    if (on_chain.count(v)) continue;
    float d = kNone;
    for (uint64_t e : ob)
      d = std::min(d, SegmentDistance(ppos[v], ppos[e >> 32], ppos[static_cast<uint32_t>(e)]));
    worst = std::max(worst, d);
  }
  return worst;
}

// The hidden test's view of every triangle the tree draws, and each node mesh's cull groups.
void AddCullGeometry(const Scene& scene, int group_triangles, GatherLod* lod) {
  ClosedParts closed = FindClosedParts(scene);
  CullGeometry& c = lod->cull;
  const size_t full = static_cast<size_t>(lod->full_triangles);
  const size_t total = full + static_cast<size_t>(lod->lod_triangles());
  c.corners.resize(3 * total);
  c.part.resize(total);
  for (size_t i = 0; i < full; ++i) {
    const uint32_t t = lod->order[i];
    for (int k = 0; k < 3; ++k) c.corners[3 * i + k] = scene.positions[3 * size_t{t} + k];
    c.part[i] = closed.of_triangle[t];
  }
  for (size_t j = 0; j < total - full; ++j) {
    int32_t part = closed.of_triangle[lod->lod_corners[3 * j] / 3];
    for (int k = 0; k < 3; ++k) {
      const uint32_t corner = lod->lod_corners[3 * j + k];
      c.corners[3 * (full + j) + k] = scene.positions[corner];
      if (closed.of_triangle[corner / 3] != part) part = -1;
    }
    c.part[full + j] = part;
  }
  c.normals.resize(total);
  for (size_t t = 0; t < total; ++t) {
    const vec3* v = &c.corners[3 * t];
    c.normals[t] = glm::cross(v[1] - v[0], v[2] - v[0]);
  }
  c.parts = std::move(closed.parts);
  c.scene_part = std::move(closed.of_triangle);
  for (GatherLod::Node& n : lod->nodes) {
    n.group_first = static_cast<int>(c.groups.size());
    for (int first = n.first; first < n.first + n.count; first += group_triangles) {
      CullGeometry::Group g;
      g.first = first;
      g.count = std::min(group_triangles, n.first + n.count - first);
      for (int t = g.first; t < g.first + g.count; ++t)
        for (int k = 0; k < 3; ++k) g.box.Extend(c.corners[3 * static_cast<size_t>(t) + k]);
      c.groups.push_back(g);
    }
    n.group_count = static_cast<int>(c.groups.size()) - n.group_first;
  }
}

}  // namespace

GatherLod BuildGatherLod(const Scene& scene, const Atlas& atlas, const GatherLodOptions& options) {
  RAD_CHECK_GT(options.chunk_triangles, 0);
  RAD_CHECK_GE(options.fanout, 2);
  RAD_CHECK_GT(options.cull_group_triangles, 0);
  RAD_CHECK_EQ(atlas.uv1.size(), scene.positions.size());
  TriangleChunks chunks = BuildTriangleChunks(scene, options.chunk_triangles);
  GatherLod out;
  out.order = std::move(chunks.order);
  const size_t ntri = out.order.size();
  out.full_triangles = static_cast<int>(ntri);
  for (size_t i = 0; i < chunks.chunks.size(); ++i) {
    GatherLod::Node leaf;
    leaf.box = chunks.chunks[i].box;
    leaf.first = chunks.chunks[i].first;
    leaf.count = chunks.chunks[i].count;
    leaf.chunk_first = static_cast<int>(i);
    leaf.chunk_count = 1;
    out.nodes.push_back(leaf);
  }
  if (ntri == 0) {
    AddCullGeometry(scene, options.cull_group_triangles, &out);
    return out;
  }

  // Welded vertices of the draw-order corners (WeldKey), and the scene corners of each vertex
  // (its wedges: one per chart meeting there), grouped. None without simplification.
  std::vector<uint32_t> remap, wedge_first(1, 0), wedges, pid;
  std::vector<vec3> position, ppos;
  size_t nv = 0;
  if (options.simplify) {
    std::vector<WeldKey> keys(3 * ntri);
    for (size_t i = 0; i < ntri; ++i) {
      const uint32_t t = out.order[i];
      for (int k = 0; k < 3; ++k) {
        const size_t c = 3 * static_cast<size_t>(t) + k;
        WeldKey& w = keys[3 * i + k];
        std::memcpy(w.pos, &scene.positions[c], sizeof(w.pos));
        w.uv0[0] = scene.uv0[c].x;
        w.uv0[1] = scene.uv0[c].y;
        w.page = atlas.triangle_page[t];
        w.material = scene.material[t];
      }
    }
    remap.resize(3 * ntri);
    nv = meshopt_generateVertexRemap(remap.data(), nullptr, 3 * ntri, keys.data(), 3 * ntri,
                                     sizeof(WeldKey));
    wedge_first.assign(nv + 1, 0);
    wedges.resize(3 * ntri);
    position.resize(nv);
    for (size_t c = 0; c < 3 * ntri; ++c) ++wedge_first[remap[c] + 1];
    for (size_t v = 0; v < nv; ++v) wedge_first[v + 1] += wedge_first[v];
    std::vector<uint32_t> fill(wedge_first.begin(), wedge_first.end() - 1);
    for (size_t c = 0; c < 3 * ntri; ++c) {
      const uint32_t v = remap[c];
      const uint32_t corner = 3 * out.order[c / 3] + static_cast<uint32_t>(c % 3);
      if (fill[v] == wedge_first[v]) position[v] = scene.positions[corner];
      wedges[fill[v]++] = corner;
    }
    // Position ids of the welded vertices: borders are where geometry ends, not seams.
    pid.resize(nv);
    const size_t np =
        meshopt_generateVertexRemap(pid.data(), nullptr, nv, position.data(), nv, sizeof(vec3));
    ppos.resize(np);
    for (size_t v = 0; v < nv; ++v) ppos[pid[v]] = position[v];
  }
  // The wedge of vertex v whose triangle faces most like `n` (its lightmap uv is the chart
  // the simplified triangle continues).
  auto best_wedge = [&](uint32_t v, const vec3& n) {
    uint32_t best = wedges[wedge_first[v]];
    float best_dot = -2.0f;
    for (uint32_t w = wedge_first[v]; w < wedge_first[v + 1]; ++w) {
      const uint32_t t = wedges[w] / 3;
      const vec3 tn = glm::cross(scene.positions[3 * t + 1] - scene.positions[3 * t],
                                 scene.positions[3 * t + 2] - scene.positions[3 * t]);
      const float len = glm::length(tn);
      const float d = len > 0 ? glm::dot(tn, n) / len : -1.0f;
      if (d > best_dot) {
        best_dot = d;
        best = wedges[w];
      }
    }
    return best;
  };

  // Level by level. Each node simplifies the full geometry below it (its children's meshes
  // would not fit together: their borders are simplified apart), as welded indices.
  std::vector<int> level(out.nodes.size());
  for (size_t i = 0; i < level.size(); ++i) level[i] = static_cast<int>(i);
  std::vector<uint32_t> local(nv, std::numeric_limits<uint32_t>::max());
  std::vector<uint32_t> globals, local_indices, simplified, kept_vertices;
  std::vector<vec3> local_positions;
  while (level.size() > 1) {
    ++out.levels;
    std::vector<int> next;
    for (size_t g = 0; g < level.size(); g += options.fanout) {
      const size_t end = std::min(level.size(), g + options.fanout);
      GatherLod::Node n;
      n.child_first = level[g];
      n.child_count = static_cast<int>(end - g);
      n.chunk_first = out.nodes[level[g]].chunk_first;
      for (size_t c = g; c < end; ++c) {
        const GatherLod::Node& child = out.nodes[level[c]];
        n.box.Extend(child.box);
        n.chunk_count += child.chunk_count;
        n.error = std::max(n.error, child.error);  // errors never shrink upwards
      }
      if (options.simplify) {
        const GatherLod::Node& last = out.nodes[n.chunk_first + n.chunk_count - 1];
        const size_t first = 3 * static_cast<size_t>(out.nodes[n.chunk_first].first);
        const size_t count = 3 * static_cast<size_t>(last.first + last.count) - first;
        const uint32_t* input = remap.data() + first;
        // The node's vertices alone (the simplifier's cost and scale follow the vertex count).
        globals.clear();
        local_positions.clear();
        local_indices.resize(count);
        for (size_t i = 0; i < count; ++i) {
          uint32_t& l = local[input[i]];
          if (l == std::numeric_limits<uint32_t>::max()) {
            l = static_cast<uint32_t>(globals.size());
            globals.push_back(input[i]);
            local_positions.push_back(position[input[i]]);
          }
          local_indices[i] = l;
        }
        for (uint32_t v : globals) local[v] = std::numeric_limits<uint32_t>::max();
        simplified.resize(count);
        float relative = 0;
        const size_t kept = meshopt_simplify(
            simplified.data(), local_indices.data(), count, &local_positions[0].x,
            local_positions.size(), sizeof(vec3), 3, kNodeRelativeError, /*options=*/0, &relative);
        kept_vertices.resize(kept);
        for (size_t i = 0; i < kept; ++i) kept_vertices[i] = globals[simplified[i]];
        // Borders are simplified too (locking them kept every mesh at least as large as its
        // border), so the error also bounds how far the border strays from the full one.
        const float border = kept > 0 && static_cast<double>(kept) <= options.keep_fraction * count
                                 ? BorderDeviation(input, count, kept_vertices, pid, ppos)
                                 : std::numeric_limits<float>::infinity();
        if (std::isfinite(border)) {
          const float scale =
              meshopt_simplifyScale(&local_positions[0].x, local_positions.size(), sizeof(vec3));
          n.error = std::max({n.error, relative * scale, border});
          n.first = out.full_triangles + static_cast<int>(out.lod_corners.size() / 3);
          n.count = static_cast<int>(kept / 3);
          for (size_t i = 0; i < kept; i += 3) {
            const uint32_t* t = &kept_vertices[i];
            const vec3 nrm =
                glm::cross(position[t[1]] - position[t[0]], position[t[2]] - position[t[0]]);
            for (int k = 0; k < 3; ++k) out.lod_corners.push_back(best_wedge(t[k], nrm));
          }
        }
      }
      next.push_back(static_cast<int>(out.nodes.size()));
      out.nodes.push_back(n);
    }
    level = std::move(next);
  }
  AddCullGeometry(scene, options.cull_group_triangles, &out);
  return out;
}

void SelectLod(const GatherLod& lod, const vec3& eye, const HemicubeFace& face, float near,
               float max_slope, bool cull, HiddenGeometry* hidden, LodSelection* out) {
  *out = LodSelection{std::move(out->ranges)};
  out->ranges.clear();
  if (lod.full_triangles == 0) return;
  Visit(lod, lod.root(), eye, face, near, max_slope, cull, hidden, out);
}

}  // namespace rad
