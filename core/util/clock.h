// Wall-clock helpers for timings in reports and logs (not for anything a result depends on).
#pragma once

#include <chrono>

namespace rad {

// Seconds elapsed since `t0` on the monotonic clock.
inline double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Seconds since the Unix epoch (job and lease times in the server's store).
inline double UnixNow() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace rad
