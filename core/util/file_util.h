// Small file helpers shared by the tools.
#pragma once

#include <string>

#include "absl/status/statusor.h"

namespace rad {

// The whole file as bytes; NOT_FOUND "<path>: cannot read" if it cannot be opened.
absl::StatusOr<std::string> ReadFileBytes(const std::string& path);
// Writes `bytes` as the whole file (created or truncated); INTERNAL "<path>: cannot write".
absl::Status WriteFileBytes(const std::string& path, const std::string& bytes);

}  // namespace rad
