// rad-bench scale (bench/scale_bench.cc): the Cornell box with a textured bumpy sphere at
// three sizes (testing/scale_scene.h): load, atlas, octree and level-of-detail build times,
// and the bake at N = 32 (texel 20 mm) with the full geometry and with the gather's level of
// detail: hemicubes per second of the captures and the lightmap's difference between them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace rad {

// Writes DIR/scale.json and the scenes under DIR/scale_scenes; `sizes`: the sphere's triangles
// (empty: 2k, 25k, 250k; quick: 2k, 25k); `lods`: bake.lod_pixels values (empty: 0, 0.5, 1;
// 0, the full geometry, is always baked first: the reference of the others).
// sample_only: no bakes; the sample gathers read a smooth synthetic lightmap.
int ScaleBench(const std::string& out_dir, bool quick, std::vector<int64_t> sizes,
               std::vector<double> lods, bool sample_only);

}  // namespace rad
