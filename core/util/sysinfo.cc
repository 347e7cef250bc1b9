#include "core/util/sysinfo.h"

#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <new>
#include <thread>

namespace rad {

std::string CpuModel() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) {
      const size_t c = line.find(':');
      if (c != std::string::npos && c + 2 <= line.size()) return line.substr(c + 2);
    }
  return "unknown CPU";
}

std::optional<int> CgroupCpuLimit(const std::string& cgroup_root) {
  auto cores = [](double quota, double period) -> std::optional<int> {
    if (quota <= 0 || period <= 0) return std::nullopt;
    return std::max(1, static_cast<int>(std::ceil(quota / period - 1e-9)));
  };
  if (std::ifstream v2(cgroup_root + "/cpu.max"); v2) {
    std::string quota;
    double period = 0;
    if (!(v2 >> quota >> period) || quota == "max") return std::nullopt;
    try {
      return cores(std::stod(quota), period);
    } catch (...) {
      return std::nullopt;
    }
  }
  std::ifstream q(cgroup_root + "/cpu/cpu.cfs_quota_us"), p(cgroup_root + "/cpu/cpu.cfs_period_us");
  double quota = -1, period = 0;
  if (q >> quota && p >> period) return cores(quota, period);
  return std::nullopt;
}

int UsableCores() {
  int n = static_cast<int>(std::thread::hardware_concurrency());
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) == 0) n = CPU_COUNT(&set);
  if (auto limit = CgroupCpuLimit(); limit) n = std::min(n, *limit);
  return std::max(1, n);
}

std::unique_ptr<std::byte[], FreeDeleter> AllocateLarge(size_t bytes) {
  constexpr size_t kHuge = size_t{2} << 20;
  const size_t size = (std::max<size_t>(bytes, 1) + kHuge - 1) / kHuge * kHuge;
  void* p = std::aligned_alloc(kHuge, size);
  if (!p) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
  madvise(p, size, MADV_HUGEPAGE);  // advice only: no error if the kernel declines
#endif
  return std::unique_ptr<std::byte[], FreeDeleter>(static_cast<std::byte*>(p));
}

int64_t PeakMemoryBytes() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<int64_t>(ru.ru_maxrss) * 1024;
}

}  // namespace rad
