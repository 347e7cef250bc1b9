// absl::Status <-> grpc::Status, at the RPC boundary only (codes map one to one).
#pragma once

#include <grpcpp/support/status.h>

#include "absl/status/status.h"

namespace rad {

absl::Status FromGrpc(const grpc::Status& s);
grpc::Status ToGrpc(const absl::Status& s);

}  // namespace rad
