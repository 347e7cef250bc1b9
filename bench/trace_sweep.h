// rad-bench trace (bench/trace_sweep.cc).
#pragma once

#include <string>

namespace rad {

// The glossy Cornell box baked once, then traced at trace.glossy_rays x
// image.samples_per_pixel; time and error against the Cycles glossy reference. Writes
// out_dir/trace.csv. quick: a small sweep (smoke test). Returns the exit code.
int TraceSweep(const std::string& out_dir, bool quick);

}  // namespace rad
