// Task payloads and results (worker.proto) packed into bytes and converted to and from core
// types: gather points and values, lightmaps, tile results. The server packs what the
// workers unpack and the reverse; both sides use this one codec. No GL, no gRPC calls.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/bake/lightmap.h"
#include "core/bake/radiosity_solver.h"
#include "core/trace/tiles.h"
#include "radiosity/v1/worker.pb.h"

namespace rad {

// Gather points: 7 little-endian 32-bit words per point (position xyz, normal xyz as float32,
// the atlas texel id as uint32).
std::string PackPoints(const std::vector<GatherPoint>& points, size_t first, size_t count);
absl::StatusOr<std::vector<GatherPoint>> UnpackPoints(const std::string& bytes);
// Gather values: 4 float32 per point (h rgb, backface).
std::string PackValues(const std::vector<GatherValue>& values);
absl::StatusOr<std::vector<GatherValue>> UnpackValues(const std::string& bytes, size_t expected);

// Lightmap pages as raw float32 RGB with a 12-byte header (width, height, pages as int32).
std::string PackLightmap(const Lightmap& lm);
absl::StatusOr<Lightmap> UnpackLightmap(const std::string& bytes);

radiosity::v1::TraceStatsMessage ToProto(const TraceStats& s);
TraceStats FromProto(const radiosity::v1::TraceStatsMessage& m);
radiosity::v1::TraceTileResult ToProto(const TileResult& r, double seconds);
// INVALID_ARGUMENT unless the result holds exactly rect's pixels.
absl::StatusOr<TileResult> FromProto(const radiosity::v1::TraceTileResult& m, const TileRect& rect);

// A worker's result checked against its task before the server records it (a broken GPU or
// a buggy or hostile worker must not bring a NaN into the solve, the image or the bake cache):
// INVALID_ARGUMENT, saying what is wrong, unless the result parses and holds exactly the
// task's points (pixels), every value finite, radiance >= 0, back-face fractions in [0, 1],
// variances >= 0 and counts >= 0. `payload` is the task's (GatherTask, TraceTileTask).
absl::Status ValidateGatherResult(const std::string& payload, const std::string& result);
absl::Status ValidateTraceTileResult(const std::string& payload, const std::string& result);

}  // namespace rad
