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
// Its grid: rows for about `triangles` triangles (2 rows columns), and point (i, j), i = 0 the
// +y pole, j wrapping at 2 rows (the same expression for every call: shared corners are
// bit-identical).
int BumpySphereRows(int64_t triangles);
vec3 BumpySpherePoint(int rows, int i, int j, float radius, vec3 centre);

// `count` random triangles in the unit cube [0, 1]^3 with edges up to `size` long
// (deterministic for a seed).
std::vector<vec3> RandomTriangles(int64_t count, float size, uint64_t seed);

}  // namespace rad
