// What machine a figure was measured on (reports and benchmarks name their device).
#pragma once

#include <string>

namespace rad {

// The CPU's model name from /proc/cpuinfo ("unknown CPU" elsewhere).
std::string CpuModel();

}  // namespace rad
