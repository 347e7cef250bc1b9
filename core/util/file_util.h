// Small file helpers shared by the tools.
#pragma once

#include <string>

#include "absl/status/statusor.h"

namespace rad {

// The whole file as bytes; NOT_FOUND "<path>: cannot read" if it cannot be opened.
absl::StatusOr<std::string> ReadFileBytes(const std::string& path);
// Writes `bytes` as the whole file (created or truncated); INTERNAL "<path>: cannot write".
absl::Status WriteFileBytes(const std::string& path, const std::string& bytes);
// Bytes an unprivileged process may still write on the filesystem holding `path` (statvfs
// f_bavail); INTERNAL if it cannot be asked.
absl::StatusOr<int64_t> FreeDiskBytes(const std::string& path);

}  // namespace rad
