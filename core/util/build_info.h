// What build this is: the project version (RAD_VERSION, from CMake's project()) and the git
// commit the binaries were built from (written at build time by cmake/BuildInfo.cmake, so all
// binaries of one build agree). Reports, cache keys and the worker version check use them.
#pragma once

#include <string>

namespace rad {

const char* GitCommit();  // 12 hex digits, or "unknown" outside a git checkout

// "VERSION COMMIT": workers must match the server's exactly (rpc/auth.h).
inline std::string BuildVersion() { return std::string(RAD_VERSION) + " " + GitCommit(); }

}  // namespace rad
