// Exit codes shared by every command-line tool (rad, rad-baker, rad-tracer, rad-server):
// 0 success; 1 bad input the user can fix (a scene, spec or option value, a missing or
// unreadable file, an unwritable output directory, a limit exceeded); 2 usage error (CLI11);
// 3 internal error or no usable device (EGL/driver). `rad watch` adds its own (docs/cli.md).
#pragma once

#include "absl/status/status.h"

namespace rad {

inline int ExitCodeFor(const absl::Status& st) {
  switch (st.code()) {
    case absl::StatusCode::kOk:
      return 0;
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kNotFound:
    case absl::StatusCode::kResourceExhausted:
    case absl::StatusCode::kFailedPrecondition:
    case absl::StatusCode::kPermissionDenied:
    case absl::StatusCode::kUnauthenticated:
      return 1;
    default:
      return 3;
  }
}

}  // namespace rad
