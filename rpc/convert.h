// Conversions between the service's protobuf messages and the types below the RPC layer
// that every party needs (digests, GL identities, job states). Task payloads convert in
// rpc/task_codec.h, status codes in rpc/grpc_status.h. Used by rad-server, the workers and
// the client. Protobuf only: no gRPC, no GL.
#pragma once

#include <string>

#include "absl/status/status.h"
#include "cas/blob_store.h"
#include "radiosity/v1/blob.pb.h"
#include "radiosity/v1/job.pb.h"

namespace rad {

BlobDigest FromProto(const radiosity::v1::Digest& d);
radiosity::v1::Digest ToProto(const BlobDigest& d);

// A baker's GL identity as it registers (ConnectRequest.gl_renderer) and as a job's bake is
// pinned to it: "GL_RENDERER / GL_VERSION". Built and split only here.
std::string GlRendererId(const std::string& renderer, const std::string& version);
struct GlRendererParts {
  std::string renderer, version;  // version empty when the id has no " / "
};
GlRendererParts SplitGlRendererId(const std::string& id);

// SUCCEEDED, FAILED or CANCELLED: the job will not change any more.
bool IsTerminal(radiosity::v1::JobState s);

}  // namespace rad
