// rad-bench bake, part 2 (bench/transport_bench.cc): re-gathering every pass against transport
// rows on the Cornell box, error against Cycles after every pass.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench/cornell_reference.h"
#include "core/scene/scene.h"

namespace rad {

struct TransportBenchRow {
  std::string mode;  // "regather" (transport_memory_mb = 0) or "transport"
  int n = 0;
  double texel_size = 0;
  int pass = 0;
  double seconds = 0;     // cumulative solve time up to this pass
  int64_t hemicubes = 0;  // rendered, cumulative
  double error = 0;       // relative L1 against the Cycles blocks
};

struct TransportBenchResult {
  std::vector<TransportBenchRow> rows;
  nlohmann::json summary;  // per case: seconds, hemicubes, bytes, capture rates, time to 1% / 0.5%
};

// N = 32, 64, 128 at the default texel size and half of it (quick: N = 32, 64 at the default),
// both modes, 8 passes with the default adaptive settings and no early stop. Needs a current
// GL context.
TransportBenchResult TransportBench(const Scene& cornell, const std::vector<Block>& blocks,
                                    bool quick);

// Relight on the demo's settings (default texel size, N = 64, tolerance 1e-3): the bake, then
// the same gatherer relit (GlGatherer::Relight) to the light's colour with red and blue
// swapped, then also the red and green walls' albedo swapped; seconds of each solve, passes,
// hemicubes rendered. Needs a current GL context.
nlohmann::json RelightBench(const Scene& cornell);

}  // namespace rad
