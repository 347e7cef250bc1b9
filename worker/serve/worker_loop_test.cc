// The worker's report split (PackCompletions): every CompleteTasks request it builds fits the
// server's 64 MiB message limit by its real serialized size, outcomes keep their order, and
// none is lost or duplicated.
#include "worker/serve/worker_loop.h"

#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace rad {
namespace {

namespace pb = radiosity::v1;

std::vector<pb::TaskOutcome> Outcomes(const std::vector<size_t>& sizes) {
  std::vector<pb::TaskOutcome> out;
  for (size_t i = 0; i < sizes.size(); ++i) {
    pb::TaskOutcome& o = out.emplace_back();
    o.set_job_id("job-0123456789abcdef");
    o.set_task_id(static_cast<int64_t>(i) + 1);
    o.set_result(std::string(sizes[i], static_cast<char>('a' + i % 26)));
  }
  return out;
}

// Every outcome once, in order, with its bytes intact; returns the outcomes per call.
std::vector<int> CheckCalls(const std::vector<pb::CompleteTasksRequest>& calls,
                            const std::vector<size_t>& sizes) {
  std::vector<int> per_call;
  int64_t next = 1;
  for (const pb::CompleteTasksRequest& c : calls) {
    EXPECT_EQ(c.worker_id(), "w-1");
    EXPECT_EQ(c.session(), "secret");
    per_call.push_back(c.outcomes_size());
    for (const pb::TaskOutcome& o : c.outcomes()) {
      EXPECT_EQ(o.task_id(), next);
      EXPECT_EQ(o.result().size(), sizes[next - 1]);
      ++next;
    }
  }
  EXPECT_EQ(next - 1, static_cast<int64_t>(sizes.size()));
  return per_call;
}

TEST(PackCompletions, SixteenTileResultsOf16MiBGoInCallsUnderTheServersLimit) {
  // --parallel 16 with 1024² tiles: 16 results of 16 MiB (256 MiB in all; one call would be
  // refused by the server's 64 MiB limit every time).
  const std::vector<size_t> sizes(16, size_t{16} << 20);
  const auto calls = PackCompletions(Outcomes(sizes), "w-1", "secret");
  for (const auto& c : calls) EXPECT_LE(c.ByteSizeLong(), kMaxCompletionBytes);
  for (const auto& c : calls) EXPECT_LT(c.ByteSizeLong(), size_t{64} << 20);
  // 16 MiB + a few bytes each: one per call (two would exceed 32 MiB).
  EXPECT_EQ(CheckCalls(calls, sizes), std::vector<int>(16, 1));
}

TEST(PackCompletions, FillsEachCallToItsLimitsByRealSerializedSize) {
  // 1 MiB results: 31 fit in 32 MiB with their framing, the 32nd would not.
  const std::vector<size_t> sizes(100, size_t{1} << 20);
  const auto calls = PackCompletions(Outcomes(sizes), "w-1", "secret");
  const std::vector<int> per = CheckCalls(calls, sizes);
  ASSERT_EQ(per.size(), 4u);
  EXPECT_EQ(per[0], 31);
  for (const auto& c : calls) EXPECT_LE(c.ByteSizeLong(), kMaxCompletionBytes);
  // Many limits and sizes: every call within the limit by its real size, and full (the next
  // call's first outcome would not have fitted, allowing the estimate's framing slack of at
  // most 10 bytes an outcome).
  uint64_t state = 7;
  for (size_t limit : {300, 1000, 4096, 100000}) {
    std::vector<size_t> random_sizes;
    for (int i = 0; i < 200; ++i) {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      random_sizes.push_back((state >> 33) % (limit / 3));
    }
    const auto got = PackCompletions(Outcomes(random_sizes), "w-1", "secret", limit);
    CheckCalls(got, random_sizes);
    for (size_t c = 0; c < got.size(); ++c) {
      EXPECT_LE(got[c].ByteSizeLong(), limit) << "limit " << limit << " call " << c;
      if (c + 1 == got.size() || got[c].outcomes_size() == kMaxCompletionOutcomes) continue;
      const size_t next = got[c + 1].outcomes(0).ByteSizeLong() + 3;
      EXPECT_GT(got[c].ByteSizeLong() + next + 10 * (got[c].outcomes_size() + 1), limit)
          << "limit " << limit << " call " << c << " was closed early";
    }
  }
}

TEST(PackCompletions, AtMost256OutcomesACallAndAnOversizedOneAlone) {
  const std::vector<size_t> small(600, 100);
  EXPECT_EQ(CheckCalls(PackCompletions(Outcomes(small), "w-1", "secret"), small),
            (std::vector<int>{256, 256, 88}));
  // One result over the limit is sent alone (the server refuses it if over 64 MiB, and the
  // task fails there, not silently here); its neighbours go in their own calls.
  const std::vector<size_t> mixed{10, 2000, 10, 10};
  EXPECT_EQ(CheckCalls(PackCompletions(Outcomes(mixed), "w-1", "secret", 1000), mixed),
            (std::vector<int>{1, 1, 2}));
  EXPECT_TRUE(PackCompletions({}, "w-1", "secret").empty());
}

}  // namespace
}  // namespace rad
