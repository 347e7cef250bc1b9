// The job store: lease order, duplicate and stale results ignored, expiry and worker loss
// requeue, bounded retries fail the job, cancel, and state surviving a reopen (the store is
// dropped without any shutdown, as a SIGKILL would).
#include "server/job_store.h"

#include <filesystem>

#include <gtest/gtest.h>
#include <sqlite3.h>

#include "absl/strings/str_cat.h"

namespace rad {
namespace {

namespace fs = std::filesystem;

std::string DbPath(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / "job_store_test";
  fs::create_directories(d);
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(d / (name + ext));
  return (d / name).string();
}

std::vector<std::pair<std::string, std::string>> Tiles(int n) {
  std::vector<std::pair<std::string, std::string>> t;
  for (int i = 0; i < n; ++i) t.push_back({"trace_tile", "tile " + std::to_string(i)});
  return t;
}

TEST(JobStore, LeasesByPriorityThenSubmissionAndIgnoresStaleResults) {
  auto store = *JobStore::Open(DbPath("order.db"));
  auto low = *store->CreateJob(0, "spec-low");
  auto high = *store->CreateJob(5, "spec-high");
  auto later = *store->CreateJob(5, "spec-later");
  ASSERT_TRUE(store->AddTasks(low.id, Tiles(2)).ok());
  ASSERT_TRUE(store->AddTasks(later.id, Tiles(2)).ok());
  ASSERT_TRUE(store->AddTasks(high.id, Tiles(2)).ok());
  auto got = *store->Lease("w1", 5, 100.0, 30.0);
  ASSERT_EQ(got.size(), 5u);
  EXPECT_EQ(got[0].job_id, high.id);
  EXPECT_EQ(got[1].job_id, high.id);
  EXPECT_EQ(got[1].task_id, 1);
  EXPECT_EQ(got[2].job_id, later.id);
  EXPECT_EQ(got[4].job_id, low.id);
  EXPECT_EQ(got[0].attempt, 1);
  EXPECT_EQ(got[0].payload, "tile 0");
  EXPECT_EQ(store->GetJob(high.id)->state, JobState::kRunning);
  // Completion by the lease holder counts once; by another worker or twice it is ignored.
  EXPECT_TRUE(*store->Complete(high.id, 0, "w1", "result"));
  EXPECT_FALSE(*store->Complete(high.id, 0, "w1", "again"));
  EXPECT_FALSE(*store->Complete(high.id, 1, "w2", "not mine"));
  const JobRecord j = *store->GetJob(high.id);
  EXPECT_EQ(j.tasks_total, 2);
  EXPECT_EQ(j.tasks_done, 1);
  EXPECT_EQ(j.spec, "spec-high");
  EXPECT_EQ((*store->Tasks(high.id))[0].result, "result");
  // A batch: one stale entry (task 0 is done), one new.
  auto batch = *store->CompleteBatch({{high.id, 0, "w1", "dup"}, {high.id, 1, "w1", "r1"}});
  EXPECT_EQ(batch, (std::vector<bool>{false, true}));
  EXPECT_EQ(store->GetJob(high.id)->tasks_done, 2);
  // A worker excluded from a job is not offered its tasks.
  auto rest = *store->Lease("w3", 10, 100.0, 30.0, {low.id});
  EXPECT_TRUE(rest.empty());  // only low's second tile is queued
  EXPECT_EQ(store->Lease("w3", 10, 100.0, 30.0)->size(), 1u);
}

TEST(JobStore, ExpiryAndWorkerLossRequeueUntilRetriesRunOut) {
  auto store = *JobStore::Open(DbPath("retry.db"), JobStore::Options{2});
  auto job = *store->CreateJob(0, "spec");
  ASSERT_TRUE(store->AddTasks(job.id, Tiles(3)).ok());
  ASSERT_EQ(store->Lease("w1", 3, 0.0, 10.0)->size(), 3u);
  EXPECT_EQ(*store->Renew("w1", 5.0, 10.0), 3);  // deadlines now 15
  EXPECT_EQ(*store->ExpireLeases(12.0), 0);
  EXPECT_EQ(*store->ExpireLeases(16.0), 3);                 // back to the queue (attempt 1 of 2)
  EXPECT_FALSE(*store->Complete(job.id, 0, "w1", "late"));  // the lease is gone
  auto again = *store->Lease("w2", 3, 20.0, 10.0);
  ASSERT_EQ(again.size(), 3u);
  EXPECT_EQ(again[0].attempt, 2);
  EXPECT_TRUE(*store->Complete(job.id, 0, "w2", "ok"));
  // w2 disappears: its remaining leases have used both attempts, so the job fails.
  EXPECT_EQ(*store->ReleaseWorker("w2"), 2);
  const JobRecord j = *store->GetJob(job.id);
  EXPECT_EQ(j.state, JobState::kFailed);
  EXPECT_NE(j.error.find("went away"), std::string::npos) << j.error;
  EXPECT_TRUE(store->Lease("w3", 3, 30.0, 10.0)->empty());
  EXPECT_EQ(store->AddTasks(job.id, Tiles(1)).code(), absl::StatusCode::kFailedPrecondition);
}

// A session the stopping server itself ends gives its tasks back as if never leased, even
// with one attempt allowed; the same loss from the worker's side uses the attempt.
TEST(JobStore, ReleasingAWorkerWithoutCountingKeepsTheAttempts) {
  auto store = *JobStore::Open(DbPath("release.db"), JobStore::Options{1});
  auto job = *store->CreateJob(0, "spec");
  ASSERT_TRUE(store->AddTasks(job.id, Tiles(2)).ok());
  auto first = *store->Lease("w1", 2, 0.0, 10.0);
  ASSERT_EQ(first.size(), 2u);
  EXPECT_EQ(first[0].attempt, 1);
  EXPECT_EQ(*store->ReleaseWorker("w1", /*count_attempt=*/false), 2);
  EXPECT_NE(store->GetJob(job.id)->state, JobState::kFailed);
  auto again = *store->Lease("w2", 2, 1.0, 10.0);
  ASSERT_EQ(again.size(), 2u) << "queued again, offered to anyone";
  EXPECT_EQ(again[0].attempt, 1) << "the released lease did not count";
  EXPECT_EQ(*store->ReleaseWorker("w2"), 2);
  EXPECT_EQ(store->GetJob(job.id)->state, JobState::kFailed) << "a counted loss uses the attempt";
}

TEST(JobStore, FailRequeuesThenFailsTheJob) {
  auto store = *JobStore::Open(DbPath("fail.db"), JobStore::Options{2});
  auto job = *store->CreateJob(0, "spec");
  ASSERT_TRUE(store->AddTasks(job.id, Tiles(1)).ok());
  ASSERT_EQ(store->Lease("w1", 1, 0.0, 10.0)->size(), 1u);
  EXPECT_EQ(*store->Fail(job.id, 0, "w2", "not mine"), TaskState::kLeased);  // stale: ignored
  EXPECT_EQ(*store->Fail(job.id, 0, "w1", "out of memory"), TaskState::kQueued);
  ASSERT_EQ(store->Lease("w1", 1, 0.0, 10.0)->size(), 1u);
  EXPECT_EQ(*store->Fail(job.id, 0, "w1", "out of memory"), TaskState::kFailed);
  EXPECT_EQ(store->GetJob(job.id)->state, JobState::kFailed);
  EXPECT_NE(store->GetJob(job.id)->error.find("out of memory"), std::string::npos);
  EXPECT_EQ(store->Fail(job.id, 7, "w1", "x").status().code(), absl::StatusCode::kNotFound);
}

TEST(JobStore, CancelAndPlannerStates) {
  auto store = *JobStore::Open(DbPath("cancel.db"));
  auto job = *store->CreateJob(0, "spec");
  ASSERT_TRUE(store->AddTasks(job.id, Tiles(4)).ok());
  ASSERT_EQ(store->Lease("w1", 2, 0.0, 10.0)->size(), 2u);
  ASSERT_TRUE(store->Cancel(job.id).ok());
  EXPECT_EQ(store->GetJob(job.id)->state, JobState::kCancelled);
  EXPECT_TRUE(store->Lease("w1", 4, 0.0, 10.0)->empty());
  EXPECT_FALSE(*store->Complete(job.id, 0, "w1", "too late"));
  EXPECT_EQ(store->Cancel(job.id).code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(store->Cancel("job-404").code(), absl::StatusCode::kNotFound);
  auto other = *store->CreateJob(0, "spec2");
  ASSERT_TRUE(store->SetJobState(other.id, JobState::kSucceeded, "").ok());
  EXPECT_EQ(store->GetJob(other.id)->state, JobState::kSucceeded);
  EXPECT_EQ(store->SetJobState("job-404", JobState::kFailed, "x").code(),
            absl::StatusCode::kNotFound);
  // A planner finishing after the cancel does not overwrite it (nor a succeeded job's state).
  EXPECT_EQ(store->SetJobState(job.id, JobState::kSucceeded, "").code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(store->GetJob(job.id)->state, JobState::kCancelled);
  EXPECT_EQ(store->SetJobState(other.id, JobState::kFailed, "late").code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(store->GetJob(other.id)->state, JobState::kSucceeded);
  EXPECT_EQ(store->ListJobs()->size(), 2u);
}

TEST(JobStore, AcknowledgedStateSurvivesReopen) {
  const std::string path = DbPath("durable.db");
  std::string id;
  {
    auto store = *JobStore::Open(path);
    auto job = *store->CreateJob(3, std::string("spec\0with nul", 13));
    id = job.id;
    ASSERT_TRUE(store->AddTasks(id, Tiles(100)).ok());
    ASSERT_EQ(store->Lease("w1", 10, 0.0, 10.0)->size(), 10u);
    for (int t = 0; t < 5; ++t) ASSERT_TRUE(*store->Complete(id, t, "w1", "r"));
    // Dropped here without any shutdown call; the WAL holds the commits.
  }
  auto store = *JobStore::Open(path);
  const JobRecord j = *store->GetJob(id);
  EXPECT_EQ(j.spec, std::string("spec\0with nul", 13));
  EXPECT_EQ(j.priority, 3);
  EXPECT_EQ(j.tasks_total, 100);
  EXPECT_EQ(j.tasks_done, 5);
  EXPECT_EQ(j.state, JobState::kRunning);
  // The 5 leases still held come back when the restarted server releases the old worker.
  EXPECT_EQ(*store->ReleaseWorker("w1"), 5);
  EXPECT_EQ(store->Lease("w2", 1000, 1.0, 10.0)->size(), 95u);
  // A second job created after the reopen continues the submission order.
  EXPECT_GT(store->CreateJob(0, "next")->seq, j.seq);
}

TEST(JobStore, PreferredTasksWaitForTheirWorkerUntilTheDeadlineOrItsLoss) {
  auto store = *JobStore::Open(DbPath("affinity.db"));
  auto job = *store->CreateJob(0, "spec");
  // Tasks 0 and 2 wait for w1 until t = 100, task 1 for w2, task 3 for anyone.
  ASSERT_TRUE(store->AddTasks(job.id, Tiles(4), {"w1", "w2", "w1", ""}, 100.0).ok());
  auto w3 = *store->Lease("w3", 4, 10.0, 30.0);
  ASSERT_EQ(w3.size(), 1u);
  EXPECT_EQ(w3[0].task_id, 3) << "only the task no worker waits for";
  auto w1 = *store->Lease("w1", 1, 10.0, 30.0);
  ASSERT_EQ(w1.size(), 1u);
  EXPECT_EQ(w1[0].task_id, 0) << "its own first";
  ASSERT_TRUE(*store->Complete(job.id, 0, "w1", "r0"));
  // w2 goes away: its task is anyone's at once; w1's task 2 still waits for w1.
  ASSERT_TRUE(store->ReleaseWorker("w2").ok());
  w3 = *store->Lease("w3", 4, 11.0, 30.0);
  ASSERT_EQ(w3.size(), 1u);
  EXPECT_EQ(w3[0].task_id, 1);
  EXPECT_TRUE(store->Lease("w3", 4, 99.0, 30.0)->empty());
  // Past the deadline w1's task is anyone's too.
  w3 = *store->Lease("w3", 4, 100.0, 30.0);
  ASSERT_EQ(w3.size(), 1u);
  EXPECT_EQ(w3[0].task_id, 2);
  ASSERT_TRUE(*store->Complete(job.id, 2, "w3", "r2"));
  auto tasks = *store->TasksRange(job.id, 0, 4);
  EXPECT_EQ(tasks[0].done_by, "w1");
  EXPECT_EQ(tasks[2].done_by, "w3");
  EXPECT_EQ(tasks[2].prefer, "w1");
  EXPECT_EQ(tasks[1].prefer, "") << "dropped with w2";
}

TEST(JobStore, UpgradesVersion2And3DatabasesInPlace) {
  for (const auto& [version, columns] :
       {std::pair{2, std::vector<std::string>{"done_by", "prefer", "prefer_until", "leased_at"}},
        std::pair{3, std::vector<std::string>{"leased_at"}}}) {
    const std::string path = DbPath(absl::StrCat("v", version, ".db"));
    {
      auto store = *JobStore::Open(path);
      auto job = *store->CreateJob(0, "spec");
      ASSERT_TRUE(store->AddTasks(job.id, Tiles(2)).ok());
    }
    {
      // Turn it back into what that version wrote: the tasks table without the later columns.
      sqlite3* db = nullptr;
      ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
      std::vector<std::string> sqls;
      for (const std::string& c : columns) sqls.push_back("ALTER TABLE tasks DROP COLUMN " + c);
      sqls.push_back(absl::StrCat("PRAGMA user_version = ", version));
      for (const std::string& sql : sqls)
        ASSERT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK) << sql;
      sqlite3_close(db);
    }
    auto store = JobStore::Open(path);
    ASSERT_TRUE(store.ok()) << version << ": " << store.status();
    auto jobs = *(*store)->ListJobs();
    ASSERT_EQ(jobs.size(), 1u);
    auto got = *(*store)->Lease("w1", 2, 10.0, 30.0);
    ASSERT_EQ(got.size(), 2u) << "the version-" << version << " tasks are still leasable";
    ASSERT_TRUE(*(*store)->Complete(jobs[0].id, 0, "w1", "r"));
    EXPECT_EQ((*(*store)->TasksRange(jobs[0].id, 0, 1))[0].done_by, "w1");
  }
}

// Heartbeats renew a lease up to its task deadline and no further: a worker whose task hangs
// (while its heartbeat thread lives) loses the task, with a reason that says so.
TEST(JobStore, TaskDeadlineEndsALeaseThatHeartbeatsKeepRenewing) {
  JobStore::Options o;
  o.max_attempts = 2;
  o.task_deadline_seconds = 60;
  auto store = *JobStore::Open(DbPath("deadline.db"), o);
  auto job = *store->CreateJob(0, "spec");
  ASSERT_TRUE(store->AddTasks(job.id, Tiles(1)).ok());
  auto got = *store->Lease("hung", 1, 10.0, 30.0);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_DOUBLE_EQ(got[0].lease_deadline, 40.0);
  EXPECT_EQ(*store->Renew("hung", 35.0, 30.0), 1);  // to 65
  EXPECT_EQ(*store->Renew("hung", 60.0, 30.0), 1);  // to min(90, 10 + 60) = 70
  EXPECT_EQ((*store->TasksRange(job.id, 0, 1))[0].lease_deadline, 70.0);
  EXPECT_EQ(*store->ExpireLeases(69.0), 0);
  EXPECT_EQ(*store->Renew("hung", 70.5, 30.0), 0) << "past the deadline: not renewed";
  EXPECT_EQ(*store->ExpireLeases(70.5), 1);
  auto again = *store->Lease("other", 1, 71.0, 30.0);
  ASSERT_EQ(again.size(), 1u);
  EXPECT_EQ(again[0].attempt, 2);
  // The second attempt hangs too: the job fails, and the error names the deadline.
  EXPECT_EQ(*store->ExpireLeases(71.0 + 61.0), 1);
  const JobRecord failed = *store->GetJob(job.id);
  EXPECT_EQ(failed.state, JobState::kFailed);
  EXPECT_NE(failed.error.find("other: ran past the task deadline of 60 s"), std::string::npos)
      << failed.error;
  // A worker that stops heartbeating is told apart.
  auto job2 = *store->CreateJob(0, "spec");
  ASSERT_TRUE(store->AddTasks(job2.id, Tiles(1)).ok());
  ASSERT_EQ(store->Lease("silent", 1, 200.0, 30.0)->size(), 1u);
  EXPECT_EQ(*store->ExpireLeases(231.0), 1);
  ASSERT_EQ(store->Lease("x", 1, 232.0, 30.0)->size(), 1u);
  EXPECT_EQ(*store->ExpireLeases(263.0), 1);
  EXPECT_NE(store->GetJob(job2.id)->error.find("x: lease expired (no heartbeat)"),
            std::string::npos)
      << store->GetJob(job2.id)->error;
}

TEST(JobStore, FailJobEndsAnUnfinishedJobAndItsTasksOnly) {
  auto store = *JobStore::Open(DbPath("failjob.db"));
  auto job = *store->CreateJob(0, "spec");
  ASSERT_TRUE(store->AddTasks(job.id, Tiles(3)).ok());
  ASSERT_EQ(store->Lease("w", 1, 10.0, 30.0)->size(), 1u);
  ASSERT_TRUE(store->FailJob(job.id, "ran past the job time limit").ok());
  const JobRecord j = *store->GetJob(job.id);
  EXPECT_EQ(j.state, JobState::kFailed);
  EXPECT_EQ(j.error, "ran past the job time limit");
  EXPECT_TRUE(store->Lease("w2", 3, 11.0, 30.0)->empty());
  const std::vector<TaskRecord> tasks = *store->TasksRange(job.id, 0, 3);
  ASSERT_EQ(tasks.size(), 3u);
  for (const TaskRecord& t : tasks) EXPECT_EQ(t.state, TaskState::kCancelled);
  EXPECT_EQ(store->FailJob(job.id, "again").code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(store->GetJob(job.id)->error, "ran past the job time limit");
  EXPECT_EQ(store->FailJob("job-none", "x").code(), absl::StatusCode::kNotFound);
}

TEST(JobStore, UnfinishedJobsSubmittedBeforeListsOnlyOldUnfinishedJobs) {
  auto store = *JobStore::Open(DbPath("old_jobs.db"));
  const auto a = *store->CreateJob(0, "spec");  // submitted now (wall clock)
  const auto b = *store->CreateJob(0, "spec");
  const auto c = *store->CreateJob(0, "spec");
  ASSERT_TRUE(store->SetJobState(b.id, JobState::kRunning, "").ok());
  ASSERT_TRUE(store->SetJobState(c.id, JobState::kSucceeded, "").ok());
  const double t = store->GetJob(a.id)->submitted_unix;
  ASSERT_GT(t, 0);
  EXPECT_TRUE(store->UnfinishedJobsSubmittedBefore(t - 1)->empty());
  EXPECT_EQ(*store->UnfinishedJobsSubmittedBefore(t + 60), (std::vector<std::string>{a.id, b.id}));
}

}  // namespace
}  // namespace rad
