#include "core/util/thread_pool.h"

#include <atomic>
#include <chrono>
#include <future>
#include <vector>

#include <gtest/gtest.h>

namespace rad {
namespace {

TEST(ThreadPool, RunsEveryItemOnceOnItsThreads) {
  ThreadPool pool(3);
  EXPECT_EQ(pool.threads(), 3);
  std::vector<std::atomic<int>> hits(1000);
  std::atomic<bool> bad_thread{false};
  pool.Run(hits.size(), [&](size_t i, int thread) {
    ++hits[i];
    if (thread < 0 || thread >= 3) bad_thread = true;
  });
  for (size_t i = 0; i < hits.size(); ++i) EXPECT_EQ(hits[i], 1) << i;
  EXPECT_FALSE(bad_thread);
  pool.Run(0, [](size_t, int) { FAIL() << "no items"; });
}

// The next job's items start while the job before still runs: the second item of job A waits
// for job B's first to begin, which a barrier between jobs would never let happen.
TEST(ThreadPool, NextJobStartsBeforeTheLastOneEnds) {
  ThreadPool pool(2);
  std::promise<void> b_started;
  std::shared_future<void> started = b_started.get_future().share();
  std::atomic<bool> a_saw_b{false};
  std::promise<void> a_done, b_done;
  pool.Submit(
      2,
      [&](size_t i, int) {
        if (i == 1)
          a_saw_b = started.wait_for(std::chrono::seconds(30)) == std::future_status::ready;
      },
      [&] { a_done.set_value(); });
  pool.Submit(
      1, [&](size_t, int) { b_started.set_value(); }, [&] { b_done.set_value(); });
  a_done.get_future().wait();
  b_done.get_future().wait();
  EXPECT_TRUE(a_saw_b);
}

// `done` runs once, after all of its job's items, and may submit the next job (a chain).
TEST(ThreadPool, DoneRunsOnceAfterItsItemsAndMayChain) {
  ThreadPool pool(2);
  std::atomic<int> items{0}, dones{0}, seen_at_done{0};
  std::promise<void> end;
  std::function<void(int)> chain = [&](int left) {
    pool.Submit(
        50, [&](size_t, int) { ++items; },
        [&, left] {
          seen_at_done = items.load();
          ++dones;
          if (left > 1) {
            chain(left - 1);
          } else {
            end.set_value();
          }
        });
  };
  chain(4);
  end.get_future().wait();
  EXPECT_EQ(items, 200);
  EXPECT_EQ(dones, 4);
  EXPECT_EQ(seen_at_done, 200);  // the last done saw every item of the chain
  bool ran = false;
  pool.Submit(
      0, [](size_t, int) {}, [&] { ran = true; });
  EXPECT_TRUE(ran);  // no items: done at once
}

}  // namespace
}  // namespace rad
