#include "core/bake/gather_lod.h"

#include <meshoptimizer.h>

#include <algorithm>
#include <cstring>
#include <limits>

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
           const HemicubeFace& face, float near, float max_slope, bool cull, LodSelection* out) {
  if (cull && !FaceSeesBox(n.box, eye, face, near)) {
    out->chunks_culled += n.chunk_count;
    return;
  }
  const bool leaf = n.child_count == 0;
  if (leaf || (max_slope > 0 && n.count > 0 && n.error <= max_slope * BoxDistance(n.box, eye))) {
    (leaf ? out->chunks_drawn : out->chunks_coarse) += leaf ? 1 : n.chunk_count;
    out->triangles += n.count;
    if (!out->ranges.empty() && out->ranges.back().first + out->ranges.back().count == n.first)
      out->ranges.back().count += n.count;
    else
      out->ranges.push_back({n.first, n.count});
    return;
  }
  for (int c = n.child_first; c < n.child_first + n.child_count; ++c)
    Visit(lod, lod.nodes[c], eye, face, near, max_slope, cull, out);
}

}  // namespace

GatherLod BuildGatherLod(const Scene& scene, const Atlas& atlas, const GatherLodOptions& options) {
  RAD_CHECK_GT(options.chunk_triangles, 0);
  RAD_CHECK_GE(options.fanout, 2);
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
  if (ntri == 0) return out;

  // Welded vertices of the draw-order corners (WeldKey), and the scene corners of each vertex
  // (its wedges: one per chart meeting there), grouped. None without simplification.
  std::vector<uint32_t> remap, wedge_first(1, 0), wedges;
  std::vector<vec3> position;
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

  // Level by level: the nodes of the level and what stands for each in its parent's input
  // (its own mesh, or its children's when it has none), as welded indices.
  std::vector<int> level(out.nodes.size());
  std::vector<std::vector<uint32_t>> mesh(out.nodes.size());
  for (size_t i = 0; i < level.size(); ++i) {
    level[i] = static_cast<int>(i);
    if (options.simplify)
      mesh[i].assign(
          remap.begin() + 3 * static_cast<size_t>(out.nodes[i].first),
          remap.begin() + 3 * static_cast<size_t>(out.nodes[i].first + out.nodes[i].count));
  }
  remap = {};
  std::vector<uint32_t> local(nv, std::numeric_limits<uint32_t>::max());
  std::vector<uint32_t> globals, input, local_indices, simplified;
  std::vector<vec3> local_positions;
  while (level.size() > 1) {
    ++out.levels;
    std::vector<int> next;
    std::vector<std::vector<uint32_t>> next_mesh;
    for (size_t g = 0; g < level.size(); g += options.fanout) {
      const size_t end = std::min(level.size(), g + options.fanout);
      GatherLod::Node n;
      n.child_first = level[g];
      n.child_count = static_cast<int>(end - g);
      n.chunk_first = out.nodes[level[g]].chunk_first;
      float child_error = 0;
      input.clear();
      for (size_t c = g; c < end; ++c) {
        const GatherLod::Node& child = out.nodes[level[c]];
        n.box.Extend(child.box);
        n.chunk_count += child.chunk_count;
        child_error = std::max(child_error, child.error);
        input.insert(input.end(), mesh[c].begin(), mesh[c].end());
      }
      n.error = child_error;
      std::vector<uint32_t> stands_for;
      if (options.simplify) {
        // The node's vertices alone (the simplifier's cost and scale follow the vertex count).
        globals.clear();
        local_positions.clear();
        local_indices.resize(input.size());
        for (size_t i = 0; i < input.size(); ++i) {
          uint32_t& l = local[input[i]];
          if (l == std::numeric_limits<uint32_t>::max()) {
            l = static_cast<uint32_t>(globals.size());
            globals.push_back(input[i]);
            local_positions.push_back(position[input[i]]);
          }
          local_indices[i] = l;
        }
        for (uint32_t v : globals) local[v] = std::numeric_limits<uint32_t>::max();
        simplified.resize(input.size());
        float relative = 0;
        const size_t kept =
            meshopt_simplify(simplified.data(), local_indices.data(), local_indices.size(),
                             &local_positions[0].x, local_positions.size(), sizeof(vec3), 3,
                             kNodeRelativeError, meshopt_SimplifyLockBorder, &relative);
        if (kept > 0 && static_cast<double>(kept) <= options.keep_fraction * input.size()) {
          const float scale =
              meshopt_simplifyScale(&local_positions[0].x, local_positions.size(), sizeof(vec3));
          n.error = child_error + relative * scale;
          n.first = out.full_triangles + static_cast<int>(out.lod_corners.size() / 3);
          n.count = static_cast<int>(kept / 3);
          stands_for.resize(kept);
          for (size_t i = 0; i < kept; ++i) stands_for[i] = globals[simplified[i]];
          for (size_t i = 0; i < kept; i += 3) {
            const vec3 nrm = glm::cross(position[stands_for[i + 1]] - position[stands_for[i]],
                                        position[stands_for[i + 2]] - position[stands_for[i]]);
            for (int k = 0; k < 3; ++k)
              out.lod_corners.push_back(best_wedge(stands_for[i + k], nrm));
          }
        } else {
          stands_for = input;
        }
      }
      next.push_back(static_cast<int>(out.nodes.size()));
      next_mesh.push_back(std::move(stands_for));
      out.nodes.push_back(n);
    }
    level = std::move(next);
    mesh = std::move(next_mesh);
  }
  return out;
}

void SelectLod(const GatherLod& lod, const vec3& eye, const HemicubeFace& face, float near,
               float max_slope, bool cull, LodSelection* out) {
  *out = LodSelection{std::move(out->ranges)};
  out->ranges.clear();
  if (lod.full_triangles == 0) return;
  Visit(lod, lod.root(), eye, face, near, max_slope, cull, out);
}

}  // namespace rad
