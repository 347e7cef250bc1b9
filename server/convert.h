// The one place where protobuf messages of the service (blob.proto, job.proto, worker.proto)
// convert to and from core types, and where task payloads are packed into bytes. Used by
// rad-server, the workers' serve modes and the client. No GL, no gRPC calls.
#pragma once

#include <string>
#include <vector>

#include <grpcpp/support/status.h>

#include "absl/status/statusor.h"
#include "core/lightmap.h"
#include "core/radiosity_solver.h"
#include "radiosity/v1/blob.pb.h"
#include "radiosity/v1/worker.pb.h"
#include "server/blob_store.h"
#include "server/job_store.h"
#include "worker/trace/tracer.h"

namespace rad {

BlobDigest FromProto(const radiosity::v1::Digest& d);
radiosity::v1::Digest ToProto(const BlobDigest& d);
absl::Status FromGrpc(const grpc::Status& s);
grpc::Status ToGrpc(const absl::Status& s);

radiosity::v1::JobState ToProto(JobState s);
// SUCCEEDED, FAILED or CANCELLED: the job will not change any more.
bool IsTerminal(radiosity::v1::JobState s);

// Gather points: 6 little-endian float32 per point.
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

}  // namespace rad
