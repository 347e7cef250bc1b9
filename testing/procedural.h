// Procedural meshes for tests and benchmarks (no files needed): triangle soups in the
// Scene::positions layout (3 corners per triangle, counter-clockwise from outside).
#pragma once

#include <cstdint>
#include <vector>

#include "core/util/math.h"

namespace rad {

// Icosphere of radius r around c: 20 * 4^subdivisions triangles, shared vertices bit-identical
// (so rays aimed at edges and vertices test watertightness).
std::vector<vec3> Icosphere(int subdivisions, float radius = 1.0f, vec3 centre = vec3(0.0f));

// A closed, bumpy sphere ("blob") of about `triangles` triangles: a latitude-longitude grid
// whose radius varies smoothly, like a scanned object. Shared corners are bit-identical.
std::vector<vec3> BumpySphere(int64_t triangles, float radius = 1.0f, vec3 centre = vec3(0.0f));

// `count` random triangles in the unit cube [0, 1]^3 with edges up to `size` long
// (deterministic for a seed).
std::vector<vec3> RandomTriangles(int64_t count, float size, uint64_t seed);

}  // namespace rad
