// rad-bench trace-vs-embree (bench/trace_vs_embree.cc).
#pragma once

#include <string>

#include "core/trace/octree.h"

namespace rad {

// Prints CSV rows and last `octree_vs_embree=<ratio>`; writes out_dir/trace_vs_embree.json
// when out_dir is not empty. quick: smaller meshes and ray sets (smoke test). Returns the
// exit code.
int TraceVsEmbree(const std::string& out_dir, bool quick, const OctreeOptions& octree = {});

}  // namespace rad
