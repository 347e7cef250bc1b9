// The image stage as one local job: load a finished bake (rad-baker's output directory),
// lay the spec's camera/image/trace settings over the bake's, build the octree, render the
// tiles on all cores and write image.exr, image.png and report.json (docs/tracer.md).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "worker/trace/tracer.h"

namespace rad {

struct LocalTraceJob {
  std::string baked_dir;
  std::string spec_path;  // optional
  std::string out_dir;
  int threads = 0;               // 0 = hardware concurrency
  float exposure_stops = 0;      // PNG only
  std::optional<TileRect> tile;  // render-tile: only this tile (x0, y0 and tile_size)
  bool octree_view = false;      // octree-view: the debug image instead of the render
  std::string command_line;      // for the report
};

absl::Status RunLocalTrace(const LocalTraceJob& job);

// Everything the tracer needs from a bake directory, with the spec laid over it.
struct LoadedBake {
  std::unique_ptr<Tracer> tracer;
  double load_seconds = 0;
  nlohmann::json bake_report;
};
absl::StatusOr<LoadedBake> LoadBake(const std::string& baked_dir, const std::string& spec_path,
                                    int threads);

}  // namespace rad
