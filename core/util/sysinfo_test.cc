#include "core/util/sysinfo.h"

#include <sched.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>

namespace rad {
namespace {
namespace fs = std::filesystem;

class CgroupDir : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("rad-cgroup-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
             "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_ / "cpu");
  }
  void TearDown() override { fs::remove_all(root_); }
  void Write(const std::string& name, const std::string& text) {
    std::ofstream(root_ / name) << text;
  }
  fs::path root_;
};

TEST_F(CgroupDir, V2QuotaRoundsUp) {
  Write("cpu.max", "250000 100000\n");  // 2.5 cores (a Kubernetes limit of 2500m)
  EXPECT_EQ(CgroupCpuLimit(root_.string()), 3);
  Write("cpu.max", "400000 100000\n");
  EXPECT_EQ(CgroupCpuLimit(root_.string()), 4);
  Write("cpu.max", "50000 100000\n");  // half a core: still one thread
  EXPECT_EQ(CgroupCpuLimit(root_.string()), 1);
}

TEST_F(CgroupDir, V2NoLimit) {
  Write("cpu.max", "max 100000\n");
  EXPECT_EQ(CgroupCpuLimit(root_.string()), std::nullopt);
  Write("cpu.max", "garbage\n");
  EXPECT_EQ(CgroupCpuLimit(root_.string()), std::nullopt);
}

TEST_F(CgroupDir, V1Quota) {
  Write("cpu/cpu.cfs_quota_us", "200000\n");
  Write("cpu/cpu.cfs_period_us", "100000\n");
  EXPECT_EQ(CgroupCpuLimit(root_.string()), 2);
  Write("cpu/cpu.cfs_quota_us", "-1\n");
  EXPECT_EQ(CgroupCpuLimit(root_.string()), std::nullopt);
}

TEST_F(CgroupDir, NoFiles) { EXPECT_EQ(CgroupCpuLimit((root_ / "absent").string()), std::nullopt); }

TEST(UsableCores, WithinAffinityMask) {
  cpu_set_t set;
  CPU_ZERO(&set);
  ASSERT_EQ(sched_getaffinity(0, sizeof(set), &set), 0);
  const int n = UsableCores();
  EXPECT_GE(n, 1);
  EXPECT_LE(n, CPU_COUNT(&set));
  if (!CgroupCpuLimit()) {
    EXPECT_EQ(n, CPU_COUNT(&set));
  }
}

}  // namespace
}  // namespace rad
