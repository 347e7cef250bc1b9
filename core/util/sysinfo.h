// What machine a figure was measured on (reports and benchmarks name their device), and how
// many cores this process may use.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>

namespace rad {

// The CPU's model name from /proc/cpuinfo ("unknown CPU" elsewhere).
std::string CpuModel();

// The cores this process may really use: the CPUs of its affinity mask (a container's cpuset),
// lowered to its cgroup CPU quota rounded up (a container's CPU limit), at least 1. Where the
// defaults say "all cores", they mean this, not std::thread::hardware_concurrency().
int UsableCores();

// The cgroup CPU quota under `cgroup_root` in cores, rounded up: v2 `cpu.max` ("QUOTA PERIOD"
// or "max PERIOD"), else v1 `cpu/cpu.cfs_quota_us` / `cpu/cpu.cfs_period_us` (-1: none).
// nullopt when there is no limit or no such file.
std::optional<int> CgroupCpuLimit(const std::string& cgroup_root = "/sys/fs/cgroup");

// Uninitialised memory for large, long-lived arrays (transport rows): 2 MiB aligned and, on
// Linux, marked for transparent huge pages, so filling it costs few page faults. Freed with
// std::free (FreeDeleter).
struct FreeDeleter {
  void operator()(void* p) const { std::free(p); }
};
std::unique_ptr<std::byte[], FreeDeleter> AllocateLarge(size_t bytes);

// Peak resident memory of this process so far, bytes (getrusage).
int64_t PeakMemoryBytes();

}  // namespace rad
