// Small file helpers shared by the tools.
#pragma once

#include <string>

#include "absl/status/statusor.h"

namespace rad {

// The whole file as bytes; NOT_FOUND "<path>: cannot read" if it cannot be opened.
absl::StatusOr<std::string> ReadFileBytes(const std::string& path);

}  // namespace rad
