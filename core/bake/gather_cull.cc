#include "core/bake/gather_cull.h"

#include <meshoptimizer.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <tuple>

namespace rad {
namespace {

int32_t Find(std::vector<int32_t>& parent, int32_t i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

void Unite(std::vector<int32_t>& parent, int32_t a, int32_t b) {
  a = Find(parent, a);
  b = Find(parent, b);
  if (a != b) parent[std::max(a, b)] = std::min(a, b);  // the lowest triangle is the root
}

}  // namespace

ClosedParts FindClosedParts(const Scene& scene) {
  const size_t n = scene.TriangleCount();
  ClosedParts out;
  out.of_triangle.assign(n, -1);
  if (n == 0) return out;
  // Position ids: corners with equal positions are one vertex (+ 0.0f turns -0 into 0, so the
  // bytewise comparison is a comparison of values; positions are finite).
  std::vector<vec3> pos(scene.positions.size());
  for (size_t c = 0; c < pos.size(); ++c) pos[c] = scene.positions[c] + vec3(0.0f);
  std::vector<uint32_t> pid(pos.size());
  meshopt_generateVertexRemap(pid.data(), nullptr, pos.size(), pos.data(), pos.size(),
                              sizeof(vec3));

  std::vector<uint8_t> bad(n, 0);
  struct Edge {
    uint64_t key;  // lo << 32 | hi of the position ids
    uint32_t triangle;
    bool forward;  // lo -> hi in the triangle's winding
  };
  std::vector<Edge> edges;
  edges.reserve(3 * n);
  for (size_t t = 0; t < n; ++t) {
    const Material& m = scene.materials[scene.material[t]];
    if (m.double_sided || m.Masked()) bad[t] = 1;
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = pid[3 * t + k], b = pid[3 * t + (k + 1) % 3];
      if (a == b) {
        bad[t] = 1;
        continue;
      }
      edges.push_back(
          {uint64_t{std::min(a, b)} << 32 | std::max(a, b), static_cast<uint32_t>(t), a < b});
    }
  }
  std::sort(edges.begin(), edges.end(), [](const Edge& x, const Edge& y) {
    return std::tie(x.key, x.triangle, x.forward) < std::tie(y.key, y.triangle, y.forward);
  });
  std::vector<int32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  for (size_t i = 0; i < edges.size();) {
    size_t j = i + 1;
    while (j < edges.size() && edges[j].key == edges[i].key) ++j;
    const bool manifold = j - i == 2 && edges[i].forward != edges[i + 1].forward &&
                          edges[i].triangle != edges[i + 1].triangle;
    for (size_t e = i; e < j; ++e) {
      Unite(parent, static_cast<int32_t>(edges[i].triangle),
            static_cast<int32_t>(edges[e].triangle));
      if (!manifold) bad[edges[e].triangle] = 1;  // an open, non-manifold or flipped edge
    }
    i = j;
  }

  // Per component (root = its lowest triangle): any bad triangle, box, then signed volume.
  for (size_t t = 0; t < n; ++t) parent[t] = Find(parent, static_cast<int32_t>(t));  // roots
  std::vector<uint8_t> root_bad(n, 0);
  std::vector<Aabb> root_box(n);
  for (size_t t = 0; t < n; ++t) {
    const int32_t r = parent[t];
    root_bad[r] |= bad[t];
    for (int k = 0; k < 3; ++k) root_box[r].Extend(scene.positions[3 * t + k]);
  }
  std::vector<double> volume(n, 0.0);
  for (size_t t = 0; t < n; ++t) {
    const int32_t r = parent[t];
    if (root_bad[r]) continue;
    const dvec3 c = dvec3(root_box[r].Center());
    const dvec3 a = dvec3(scene.positions[3 * t]) - c, b = dvec3(scene.positions[3 * t + 1]) - c,
                d = dvec3(scene.positions[3 * t + 2]) - c;
    volume[r] += glm::dot(a, glm::cross(b, d)) / 6.0;
  }
  std::vector<int32_t> part_of_root(n, -1);
  for (size_t t = 0; t < n; ++t) {
    const int32_t r = parent[t];
    if (root_bad[r]) continue;
    if (part_of_root[r] < 0) {
      const double diag = root_box[r].Diagonal();
      if (!(std::abs(volume[r]) > 1e-9 * diag * diag * diag)) {
        root_bad[r] = 1;  // flat: two layers of one surface
        continue;
      }
      part_of_root[r] = static_cast<int32_t>(out.parts.size());
      out.parts.push_back({root_box[r], volume[r] > 0, 0});
    }
    out.of_triangle[t] = part_of_root[r];
    ++out.parts[part_of_root[r]].triangles;
  }
  return out;
}

HiddenGeometry::HiddenGeometry(const CullGeometry* geometry)
    : geo_(geometry),
      group_stamp_(geometry->groups.size(), 0),
      part_stamp_(geometry->parts.size(), 0),
      group_hidden_(geometry->groups.size(), 0),
      part_air_(geometry->parts.size(), 0) {}

void HiddenGeometry::Begin(const vec3& eye, const vec3& normal, int32_t own_part) {
  eye_ = eye;
  normal_ = normal;
  own_part_ = own_part;
  if (++stamp_ == 0) {  // wrapped: forget every memo
    std::fill(group_stamp_.begin(), group_stamp_.end(), 0);
    std::fill(part_stamp_.begin(), part_stamp_.end(), 0);
    stamp_ = 1;
  }
}

bool HiddenGeometry::AirSide(int32_t part) {
  if (part_stamp_[part] != stamp_) {
    part_stamp_[part] = stamp_;
    const ClosedParts::Part& p = geo_->parts[part];
    const bool outside_box =
        glm::any(glm::lessThan(eye_, p.box.lo)) || glm::any(glm::greaterThan(eye_, p.box.hi));
    part_air_[part] = part == own_part_ || (p.outward && outside_box);
  }
  return part_air_[part] != 0;
}

bool HiddenGeometry::Test(const CullGeometry::Group& g) {
  // The box against the base plane: entirely at or below it, every triangle is; entirely
  // above, none is (only back faces can then be hidden).
  const vec3 c = g.box.Center() - eye_, h = 0.5f * (g.box.hi - g.box.lo);
  const float centre = glm::dot(normal_, c), reach = glm::dot(glm::abs(normal_), h);
  if (centre + reach <= 0) return true;
  const bool above = centre - reach > 0;
  for (int t = g.first; t < g.first + g.count; ++t) {
    const vec3* v = &geo_->corners[3 * static_cast<size_t>(t)];
    const vec3 a = v[0] - eye_;
    if (!above && glm::dot(normal_, a) <= 0 && glm::dot(normal_, v[1] - eye_) <= 0 &&
        glm::dot(normal_, v[2] - eye_) <= 0)
      continue;  // at or below the base plane
    const int32_t p = geo_->part[t];
    if (p < 0 || !AirSide(p)) return false;
    const vec3& nt = geo_->normals[t];
    // (E - v0) . n < 0: E behind the plane; edge-on (within 1e-6 |a| |n|) is drawn.
    const float s = glm::dot(a, nt);
    if (!(s > 0 && s * s > 1e-12f * glm::dot(a, a) * glm::dot(nt, nt))) return false;
  }
  return true;
}

bool HiddenGeometry::Hidden(int group) {
  if (group_stamp_[group] != stamp_) {
    group_stamp_[group] = stamp_;
    group_hidden_[group] = Test(geo_->groups[group]);
  }
  return group_hidden_[group] != 0;
}

}  // namespace rad
