#include "server/job_store.h"

#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <random>

#include "absl/strings/str_cat.h"
#include "server/sqlite_util.h"

namespace rad {

using sqlite_util::Stmt;
using sqlite_util::Transaction;

const char* JobStateName(JobState s) {
  switch (s) {
    case JobState::kQueued:
      return "queued";
    case JobState::kRunning:
      return "running";
    case JobState::kSucceeded:
      return "succeeded";
    case JobState::kFailed:
      return "failed";
    case JobState::kCancelled:
      return "cancelled";
  }
  return "?";
}

const char* TaskStateName(TaskState s) {
  switch (s) {
    case TaskState::kQueued:
      return "queued";
    case TaskState::kLeased:
      return "leased";
    case TaskState::kDone:
      return "done";
    case TaskState::kFailed:
      return "failed";
    case TaskState::kCancelled:
      return "cancelled";
  }
  return "?";
}

namespace {

constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS jobs(
  id TEXT PRIMARY KEY, seq INTEGER NOT NULL, priority INTEGER NOT NULL, state INTEGER NOT NULL,
  spec BLOB NOT NULL, error TEXT NOT NULL DEFAULT '', meta BLOB NOT NULL DEFAULT '',
  bake_key TEXT NOT NULL DEFAULT '', submitted REAL NOT NULL DEFAULT 0,
  finished REAL NOT NULL DEFAULT 0, renderer TEXT NOT NULL DEFAULT '');
CREATE INDEX IF NOT EXISTS jobs_bake_key ON jobs(bake_key, state);
CREATE TABLE IF NOT EXISTS tasks(
  job_id TEXT NOT NULL, task_id INTEGER NOT NULL, kind TEXT NOT NULL, payload BLOB NOT NULL,
  state INTEGER NOT NULL DEFAULT 0, attempt INTEGER NOT NULL DEFAULT 0,
  lease_owner TEXT NOT NULL DEFAULT '', lease_deadline REAL NOT NULL DEFAULT 0,
  result BLOB NOT NULL DEFAULT '', priority INTEGER NOT NULL, job_seq INTEGER NOT NULL,
  done_by TEXT NOT NULL DEFAULT '', prefer TEXT NOT NULL DEFAULT '',
  prefer_until REAL NOT NULL DEFAULT 0, leased_at REAL NOT NULL DEFAULT 0,
  PRIMARY KEY(job_id, task_id));
CREATE INDEX IF NOT EXISTS tasks_queue ON tasks(state, priority DESC, job_seq, task_id);
CREATE INDEX IF NOT EXISTS tasks_owner ON tasks(lease_owner, state);
)sql";

JobRecord ReadJob(const Stmt& s) {
  JobRecord j;
  j.id = s.Blob(0);
  j.seq = s.Int(1);
  j.priority = static_cast<int>(s.Int(2));
  j.state = static_cast<JobState>(s.Int(3));
  j.spec = s.Blob(4);
  j.error = s.Blob(5);
  j.tasks_total = s.Int(6);
  j.tasks_done = s.Int(7);
  j.meta = s.Blob(8);
  j.bake_key = s.Blob(9);
  j.submitted_unix = s.Real(10);
  j.finished_unix = s.Real(11);
  j.gl_renderer = s.Blob(12);
  return j;
}

constexpr const char* kJobColumns =
    "j.id, j.seq, j.priority, j.state, j.spec, j.error, "
    "(SELECT COUNT(*) FROM tasks t WHERE t.job_id = j.id), "
    "(SELECT COUNT(*) FROM tasks t WHERE t.job_id = j.id AND t.state = 2), "
    "j.meta, j.bake_key, j.submitted, j.finished, j.renderer";

double WallClock() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// Schema version in PRAGMA user_version: a data directory of another version is refused,
// except versions 2 and 3, which are upgraded in place (3 added the tasks' done_by, prefer
// and prefer_until columns, 4 their leased_at).
constexpr int kSchemaVersion = 4;
constexpr const char* kUpgradeFrom2 = R"sql(
ALTER TABLE tasks ADD COLUMN done_by TEXT NOT NULL DEFAULT '';
ALTER TABLE tasks ADD COLUMN prefer TEXT NOT NULL DEFAULT '';
ALTER TABLE tasks ADD COLUMN prefer_until REAL NOT NULL DEFAULT 0;
)sql";
constexpr const char* kUpgradeFrom3 = R"sql(
ALTER TABLE tasks ADD COLUMN leased_at REAL NOT NULL DEFAULT 0;
)sql";

}  // namespace

absl::StatusOr<std::unique_ptr<JobStore>> JobStore::Open(const std::string& path, Options o) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) !=
      SQLITE_OK) {
    const std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    return absl::PermissionDeniedError(absl::StrCat(path, ": ", msg));
  }
  std::unique_ptr<JobStore> store(new JobStore(db, o));
  for (const char* sql :
       {"PRAGMA journal_mode=WAL", "PRAGMA synchronous=FULL", "PRAGMA busy_timeout=5000"})
    if (auto st = store->Exec(sql); !st.ok())
      return absl::Status(st.code(), absl::StrCat(path, ": ", st.message()));
  int64_t version = 0, tables = 0;
  {
    Stmt v(db, "PRAGMA user_version");
    if (v.Step()) version = v.Int(0);
    Stmt t(db, "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = 'jobs'");
    if (t.Step()) tables = t.Int(0);
  }
  for (auto [from, sql] : {std::pair{2, kUpgradeFrom2}, std::pair{3, kUpgradeFrom3}}) {
    if (tables == 0 || version != from) continue;
    if (auto st = store->Exec(sql); !st.ok())
      return absl::Status(st.code(), absl::StrCat(path, ": upgrading the schema: ", st.message()));
    version = from + 1;
  }
  if (tables > 0 && version != kSchemaVersion)
    return absl::FailedPreconditionError(absl::StrCat(path, ": job database schema version ",
                                                      version, ", this build uses ", kSchemaVersion,
                                                      " (use a new --data directory)"));
  if (auto st = store->Exec(kSchema); !st.ok())
    return absl::Status(st.code(), absl::StrCat(path, ": ", st.message()));
  if (auto st = store->Exec(absl::StrCat("PRAGMA user_version = ", kSchemaVersion)); !st.ok())
    return st;
  return store;
}

JobStore::~JobStore() { sqlite3_close(db_); }

absl::Status JobStore::Exec(const std::string& sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : "error";
    sqlite3_free(err);
    return absl::InternalError(absl::StrCat("sqlite: ", msg));
  }
  return absl::OkStatus();
}

absl::StatusOr<JobRecord> JobStore::CreateJob(int priority, const std::string& spec,
                                              const std::string& bake_key) {
  std::lock_guard<std::mutex> lock(mu_);
  Transaction tx(db_);
  if (auto st = tx.Begun(); !st.ok()) return st;
  Stmt max(db_, "SELECT COALESCE(MAX(seq), 0) FROM jobs");
  int64_t seq = max.Step() ? max.Int(0) + 1 : 1;
  if (auto st = max.status(); !st.ok()) return st;
  static thread_local std::mt19937_64 rng{std::random_device{}()};
  JobRecord j;
  j.seq = seq;
  j.priority = priority;
  j.spec = spec;
  j.id = absl::StrCat("job-", seq, "-", absl::Hex(rng() & 0xffffff, absl::kZeroPad6));
  j.bake_key = bake_key;
  j.submitted_unix = WallClock();
  Stmt ins(db_,
           "INSERT INTO jobs(id, seq, priority, state, spec, bake_key, submitted) "
           "VALUES(?, ?, ?, 0, ?, ?, ?)");
  ins.BindText(1, j.id).Bind(2, seq).Bind(3, static_cast<int64_t>(priority)).Bind(4, spec);
  ins.BindText(5, bake_key).Bind(6, j.submitted_unix);
  if (auto st = ins.Run(); !st.ok()) return st;
  if (auto st = tx.Commit(); !st.ok()) return st;
  return j;
}

absl::Status JobStore::AddTasks(const std::string& job_id,
                                const std::vector<std::pair<std::string, std::string>>& tasks,
                                const std::vector<std::string>& prefer, double prefer_until) {
  std::lock_guard<std::mutex> lock(mu_);
  Transaction tx(db_);
  if (auto st = tx.Begun(); !st.ok()) return st;
  Stmt job(db_, "SELECT seq, priority, state FROM jobs WHERE id = ?");
  job.BindText(1, job_id);
  if (!job.Step()) {
    if (auto st = job.status(); !st.ok()) return st;
    return absl::NotFoundError(absl::StrCat("job ", job_id, " does not exist"));
  }
  const int64_t seq = job.Int(0), priority = job.Int(1);
  const auto state = static_cast<JobState>(job.Int(2));
  if (IsTerminal(state))
    return absl::FailedPreconditionError(
        absl::StrCat("job ", job_id, " is ", JobStateName(state), ": no new tasks"));
  Stmt last(db_, "SELECT COALESCE(MAX(task_id), -1) FROM tasks WHERE job_id = ?");
  last.BindText(1, job_id);
  int64_t next = last.Step() ? last.Int(0) + 1 : 0;
  for (size_t i = 0; i < tasks.size(); ++i) {
    const auto& [kind, payload] = tasks[i];
    Stmt ins(db_,
             "INSERT INTO tasks(job_id, task_id, kind, payload, priority, job_seq, prefer, "
             "prefer_until) VALUES(?, ?, ?, ?, ?, ?, ?, ?)");
    ins.BindText(1, job_id)
        .Bind(2, next++)
        .BindText(3, kind)
        .Bind(4, payload)
        .Bind(5, priority)
        .Bind(6, seq)
        .BindText(7, i < prefer.size() ? prefer[i] : std::string())
        .Bind(8, prefer_until);
    if (auto st = ins.Run(); !st.ok()) return st;
  }
  return tx.Commit();
}

absl::StatusOr<std::vector<TaskRecord>> JobStore::Lease(const std::string& worker, int max_tasks,
                                                        double now, double lease_seconds,
                                                        const std::vector<std::string>& skip,
                                                        const std::vector<std::string>& kinds) {
  std::lock_guard<std::mutex> lock(mu_);
  Transaction tx(db_);
  if (auto st = tx.Begun(); !st.ok()) return st;
  // A task preferred for another worker waits for it until prefer_until.
  std::string sql =
      "SELECT job_id, task_id, kind, payload, attempt FROM tasks WHERE state = 0 AND "
      "(prefer = '' OR prefer = ? OR prefer_until <= ?)";
  if (!skip.empty()) {
    sql += " AND job_id NOT IN (";
    for (size_t i = 0; i < skip.size(); ++i) sql += i ? ", ?" : "?";
    sql += ")";
  }
  if (!kinds.empty()) {
    sql += " AND kind IN (";
    for (size_t i = 0; i < kinds.size(); ++i) sql += i ? ", ?" : "?";
    sql += ")";
  }
  sql += " ORDER BY priority DESC, job_seq, prefer = ? DESC, task_id LIMIT ?";
  Stmt q(db_, sql);
  q.BindText(1, worker).Bind(2, now);
  int b = 3;
  for (const std::string& j : skip) q.BindText(b++, j);
  for (const std::string& k : kinds) q.BindText(b++, k);
  q.BindText(b++, worker);
  q.Bind(b, static_cast<int64_t>(max_tasks));
  std::vector<TaskRecord> out;
  while (q.Step()) {
    TaskRecord t;
    t.job_id = q.Blob(0);
    t.task_id = q.Int(1);
    t.kind = q.Blob(2);
    t.payload = q.Blob(3);
    t.attempt = static_cast<int>(q.Int(4)) + 1;
    t.state = TaskState::kLeased;
    t.lease_owner = worker;
    t.lease_deadline = now + std::min(lease_seconds, options_.task_deadline_seconds);
    out.push_back(std::move(t));
  }
  if (auto st = q.status(); !st.ok()) return st;
  for (const TaskRecord& t : out) {
    Stmt u(db_,
           "UPDATE tasks SET state = 1, attempt = ?, lease_owner = ?, lease_deadline = ?, "
           "leased_at = ? WHERE job_id = ? AND task_id = ?");
    u.Bind(1, static_cast<int64_t>(t.attempt)).BindText(2, worker).Bind(3, t.lease_deadline);
    u.Bind(4, now).BindText(5, t.job_id).Bind(6, t.task_id);
    if (auto st = u.Run(); !st.ok()) return st;
    Stmt j(db_, "UPDATE jobs SET state = 1 WHERE id = ? AND state = 0");
    j.BindText(1, t.job_id);
    if (auto st = j.Run(); !st.ok()) return st;
  }
  if (auto st = tx.Commit(); !st.ok()) return st;
  return out;
}

absl::StatusOr<int> JobStore::Renew(const std::string& worker, double now, double lease_seconds) {
  std::lock_guard<std::mutex> lock(mu_);
  // Never past the task's deadline: heartbeats say the worker lives, not that the task moves.
  Stmt u(db_,
         "UPDATE tasks SET lease_deadline = MIN(?, leased_at + ?) WHERE lease_owner = ? AND "
         "state = 1 AND leased_at + ? > ?");
  u.Bind(1, now + lease_seconds).Bind(2, options_.task_deadline_seconds).BindText(3, worker);
  u.Bind(4, options_.task_deadline_seconds).Bind(5, now);
  if (auto st = u.Run(); !st.ok()) return st;
  return sqlite3_changes(db_);
}

absl::StatusOr<bool> JobStore::Complete(const std::string& job_id, int64_t task_id,
                                        const std::string& worker, const std::string& result) {
  auto done = CompleteBatch({{job_id, task_id, worker, result}});
  if (!done.ok()) return done.status();
  return (*done)[0];
}

absl::StatusOr<std::vector<bool>> JobStore::CompleteBatch(const std::vector<Completion>& batch) {
  std::lock_guard<std::mutex> lock(mu_);
  Transaction tx(db_);
  if (auto st = tx.Begun(); !st.ok()) return st;
  std::vector<bool> out;
  out.reserve(batch.size());
  for (const Completion& c : batch) {
    Stmt u(db_,
           "UPDATE tasks SET state = 2, result = ?, lease_owner = '', done_by = ?4 "
           "WHERE job_id = ?2 AND task_id = ?3 AND state = 1 AND lease_owner = ?4");
    u.Bind(1, c.result).BindText(2, c.job_id).Bind(3, c.task_id).BindText(4, c.worker);
    if (auto st = u.Run(); !st.ok()) return st;
    out.push_back(sqlite3_changes(db_) == 1);
  }
  if (auto st = tx.Commit(); !st.ok()) return st;
  return out;
}

absl::Status JobStore::FailOrRequeueLocked(const std::string& job_id, int64_t task_id, int attempt,
                                           const std::string& reason, TaskState* out) {
  if (attempt < options_.max_attempts) {
    Stmt u(db_,
           "UPDATE tasks SET state = 0, lease_owner = '', lease_deadline = 0 "
           "WHERE job_id = ? AND task_id = ?");
    u.BindText(1, job_id).Bind(2, task_id);
    *out = TaskState::kQueued;
    return u.Run();
  }
  Stmt u(
      db_,
      "UPDATE tasks SET state = 3, lease_owner = '', result = ? WHERE job_id = ? AND task_id = ?");
  u.Bind(1, reason).BindText(2, job_id).Bind(3, task_id);
  if (auto st = u.Run(); !st.ok()) return st;
  Stmt j(db_,
         "UPDATE jobs SET state = 3, error = ?, finished = ? WHERE id = ? AND state IN (0, 1)");
  j.BindText(1, absl::StrCat("task ", task_id, " failed ", attempt, " times; last: ", reason))
      .Bind(2, WallClock())
      .BindText(3, job_id);
  if (auto st = j.Run(); !st.ok()) return st;
  Stmt c(db_, "UPDATE tasks SET state = 4, lease_owner = '' WHERE job_id = ? AND state IN (0, 1)");
  c.BindText(1, job_id);
  *out = TaskState::kFailed;
  return c.Run();
}

absl::StatusOr<TaskState> JobStore::Fail(const std::string& job_id, int64_t task_id,
                                         const std::string& worker, const std::string& reason,
                                         bool count_attempt) {
  std::lock_guard<std::mutex> lock(mu_);
  Transaction tx(db_);
  if (auto st = tx.Begun(); !st.ok()) return st;
  Stmt q(db_, "SELECT attempt, state, lease_owner FROM tasks WHERE job_id = ? AND task_id = ?");
  q.BindText(1, job_id).Bind(2, task_id);
  if (!q.Step()) {
    if (auto st = q.status(); !st.ok()) return st;
    return absl::NotFoundError(absl::StrCat("task ", job_id, "/", task_id, " does not exist"));
  }
  const auto state = static_cast<TaskState>(q.Int(1));
  if (state != TaskState::kLeased || q.Blob(2) != worker) return state;  // stale: ignored
  if (!count_attempt) {
    Stmt u(db_,
           "UPDATE tasks SET state = 0, attempt = attempt - 1, lease_owner = '', "
           "lease_deadline = 0 WHERE job_id = ? AND task_id = ?");
    u.BindText(1, job_id).Bind(2, task_id);
    if (auto st = u.Run(); !st.ok()) return st;
    if (auto st = tx.Commit(); !st.ok()) return st;
    return TaskState::kQueued;
  }
  TaskState out;
  if (auto st = FailOrRequeueLocked(job_id, task_id, static_cast<int>(q.Int(0)), reason, &out);
      !st.ok())
    return st;
  if (auto st = tx.Commit(); !st.ok()) return st;
  return out;
}

absl::StatusOr<int> JobStore::ExpireLeases(double now) {
  std::lock_guard<std::mutex> lock(mu_);
  Transaction tx(db_);
  if (auto st = tx.Begun(); !st.ok()) return st;
  Stmt q(db_,
         "SELECT job_id, task_id, attempt, leased_at, lease_owner FROM tasks WHERE state = 1 AND "
         "lease_deadline < ?");
  q.Bind(1, now);
  struct Expired {
    std::string job, owner;
    int64_t task;
    int attempt;
    bool overdue;  // past its task deadline (not a silent worker)
  };
  std::vector<Expired> expired;
  while (q.Step())
    expired.push_back({q.Blob(0), q.Blob(4), q.Int(1), static_cast<int>(q.Int(2)),
                       q.Real(3) + options_.task_deadline_seconds <= now});
  if (auto st = q.status(); !st.ok()) return st;
  for (const Expired& e : expired) {
    const std::string reason = e.overdue ? absl::StrCat(e.owner, ": ran past the task deadline of ",
                                                        options_.task_deadline_seconds,
                                                        " s (rad-server --task-deadline-seconds)")
                                         : absl::StrCat(e.owner, ": lease expired (no heartbeat)");
    TaskState out;
    if (auto st = FailOrRequeueLocked(e.job, e.task, e.attempt, reason, &out); !st.ok()) return st;
  }
  if (auto st = tx.Commit(); !st.ok()) return st;
  return static_cast<int>(expired.size());
}

absl::StatusOr<int> JobStore::ReleaseWorker(const std::string& worker, bool count_attempt) {
  std::lock_guard<std::mutex> lock(mu_);
  Transaction tx(db_);
  if (auto st = tx.Begun(); !st.ok()) return st;
  if (!count_attempt) {
    Stmt u(db_,
           "UPDATE tasks SET state = 0, attempt = MAX(attempt - 1, 0), lease_owner = '', "
           "lease_deadline = 0 WHERE state = 1 AND lease_owner = ?");
    u.BindText(1, worker);
    if (auto st = u.Run(); !st.ok()) return st;
    const int n = sqlite3_changes(db_);
    Stmt drop(db_, "UPDATE tasks SET prefer = '' WHERE state = 0 AND prefer = ?");
    drop.BindText(1, worker);
    if (auto st = drop.Run(); !st.ok()) return st;
    if (auto st = tx.Commit(); !st.ok()) return st;
    return n;
  }
  Stmt q(db_, "SELECT job_id, task_id, attempt FROM tasks WHERE state = 1 AND lease_owner = ?");
  q.BindText(1, worker);
  std::vector<std::tuple<std::string, int64_t, int>> held;
  while (q.Step()) held.emplace_back(q.Blob(0), q.Int(1), static_cast<int>(q.Int(2)));
  if (auto st = q.status(); !st.ok()) return st;
  for (const auto& [job, task, attempt] : held) {
    TaskState out;
    if (auto st = FailOrRequeueLocked(job, task, attempt, "worker " + worker + " went away", &out);
        !st.ok())
      return st;
  }
  // What it held (transport rows) went with it: its preferred tasks are anyone's now.
  Stmt drop(db_, "UPDATE tasks SET prefer = '' WHERE state = 0 AND prefer = ?");
  drop.BindText(1, worker);
  if (auto st = drop.Run(); !st.ok()) return st;
  if (auto st = tx.Commit(); !st.ok()) return st;
  return static_cast<int>(held.size());
}

absl::Status JobStore::Cancel(const std::string& job_id) {
  return EndJob(job_id, JobState::kCancelled, "");
}

absl::Status JobStore::FailJob(const std::string& job_id, const std::string& error) {
  return EndJob(job_id, JobState::kFailed, error);
}

absl::Status JobStore::EndJob(const std::string& job_id, JobState state, const std::string& error) {
  std::lock_guard<std::mutex> lock(mu_);
  Transaction tx(db_);
  if (auto st = tx.Begun(); !st.ok()) return st;
  Stmt q(db_, "SELECT state FROM jobs WHERE id = ?");
  q.BindText(1, job_id);
  if (!q.Step()) {
    if (auto st = q.status(); !st.ok()) return st;
    return absl::NotFoundError(absl::StrCat("job ", job_id, " does not exist"));
  }
  const auto now_state = static_cast<JobState>(q.Int(0));
  if (IsTerminal(now_state))
    return absl::FailedPreconditionError(
        absl::StrCat("job ", job_id, " already ended: ", JobStateName(now_state)));
  Stmt j(db_, "UPDATE jobs SET state = ?, error = ?, finished = ? WHERE id = ?");
  j.Bind(1, static_cast<int64_t>(state)).BindText(2, error).Bind(3, WallClock());
  j.BindText(4, job_id);
  if (auto st = j.Run(); !st.ok()) return st;
  Stmt t(db_, "UPDATE tasks SET state = 4, lease_owner = '' WHERE job_id = ? AND state IN (0, 1)");
  t.BindText(1, job_id);
  if (auto st = t.Run(); !st.ok()) return st;
  return tx.Commit();
}

absl::StatusOr<int64_t> JobStore::CountTasks(const std::string& job_id, const std::string& kind,
                                             TaskState state) {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt q(db_, "SELECT COUNT(*) FROM tasks WHERE job_id = ? AND kind = ? AND state = ?");
  q.BindText(1, job_id).BindText(2, kind).Bind(3, static_cast<int64_t>(state));
  if (!q.Step()) return q.status().ok() ? absl::InternalError("no count") : q.status();
  return q.Int(0);
}

absl::Status JobStore::SetJobState(const std::string& job_id, JobState state,
                                   const std::string& error) {
  std::lock_guard<std::mutex> lock(mu_);
  const bool ended = IsTerminal(state);
  // Only a job that has not ended changes: a cancel is never overwritten by a planner that
  // finishes at the same moment (one statement, so no check-then-set race).
  Stmt u(db_,
         "UPDATE jobs SET state = ?, error = ?, finished = ? WHERE id = ? AND state IN (?, ?)");
  u.Bind(1, static_cast<int64_t>(state)).BindText(2, error).Bind(3, ended ? WallClock() : 0.0);
  u.BindText(4, job_id)
      .Bind(5, static_cast<int64_t>(JobState::kQueued))
      .Bind(6, static_cast<int64_t>(JobState::kRunning));
  if (auto st = u.Run(); !st.ok()) return st;
  if (sqlite3_changes(db_) == 1) return absl::OkStatus();
  Stmt q(db_, "SELECT state FROM jobs WHERE id = ?");
  q.BindText(1, job_id);
  if (!q.Step()) {
    if (auto st = q.status(); !st.ok()) return st;
    return absl::NotFoundError(absl::StrCat("job ", job_id, " does not exist"));
  }
  return absl::FailedPreconditionError(absl::StrCat(
      "job ", job_id, " already ended (", JobStateName(static_cast<JobState>(q.Int(0))), ")"));
}

absl::StatusOr<JobRecord> JobStore::GetJob(const std::string& job_id) {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt q(db_, absl::StrCat("SELECT ", kJobColumns, " FROM jobs j WHERE j.id = ?"));
  q.BindText(1, job_id);
  if (!q.Step()) {
    if (auto st = q.status(); !st.ok()) return st;
    return absl::NotFoundError(absl::StrCat("job ", job_id, " does not exist"));
  }
  return ReadJob(q);
}

absl::StatusOr<std::vector<JobRecord>> JobStore::ListJobs() {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt q(db_, absl::StrCat("SELECT ", kJobColumns, " FROM jobs j ORDER BY j.priority DESC, j.seq"));
  std::vector<JobRecord> out;
  while (q.Step()) out.push_back(ReadJob(q));
  if (auto st = q.status(); !st.ok()) return st;
  return out;
}

absl::StatusOr<std::vector<std::string>> JobStore::UnfinishedJobsSubmittedBefore(double unix_time) {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt q(db_,
         "SELECT id FROM jobs WHERE state IN (?, ?) AND submitted > 0 AND submitted < ? "
         "ORDER BY seq");
  q.Bind(1, static_cast<int64_t>(JobState::kQueued))
      .Bind(2, static_cast<int64_t>(JobState::kRunning))
      .Bind(3, unix_time);
  std::vector<std::string> out;
  while (q.Step()) out.push_back(q.Blob(0));
  if (auto st = q.status(); !st.ok()) return st;
  return out;
}

absl::StatusOr<std::vector<TaskRecord>> JobStore::Tasks(const std::string& job_id) {
  return TasksRange(job_id, 0, int64_t{1} << 62);
}

absl::Status JobStore::SetJobMeta(const std::string& job_id, const std::string& meta) {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt u(db_, "UPDATE jobs SET meta = ? WHERE id = ?");
  u.Bind(1, meta).BindText(2, job_id);
  if (auto st = u.Run(); !st.ok()) return st;
  if (sqlite3_changes(db_) != 1)
    return absl::NotFoundError(absl::StrCat("job ", job_id, " does not exist"));
  return absl::OkStatus();
}

absl::StatusOr<std::string> JobStore::PinRenderer(const std::string& job_id,
                                                  const std::string& renderer) {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt u(db_, "UPDATE jobs SET renderer = ? WHERE id = ? AND renderer = ''");
  u.BindText(1, renderer).BindText(2, job_id);
  if (auto st = u.Run(); !st.ok()) return st;
  Stmt q(db_, "SELECT renderer FROM jobs WHERE id = ?");
  q.BindText(1, job_id);
  if (!q.Step()) {
    if (auto st = q.status(); !st.ok()) return st;
    return absl::NotFoundError(absl::StrCat("job ", job_id, " does not exist"));
  }
  return q.Blob(0);
}

absl::StatusOr<int> JobStore::ReleaseAllLeases() {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt u(db_,
         "UPDATE tasks SET state = 0, attempt = MAX(attempt - 1, 0), lease_owner = '', "
         "lease_deadline = 0 WHERE state = 1");
  if (auto st = u.Run(); !st.ok()) return st;
  return sqlite3_changes(db_);
}

absl::StatusOr<JobRecord> JobStore::FindBakeJob(const std::string& bake_key) {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt q(db_, absl::StrCat("SELECT ", kJobColumns,
                           " FROM jobs j WHERE j.bake_key = ? AND j.state = 2 "
                           "ORDER BY j.seq DESC LIMIT 1"));
  q.BindText(1, bake_key);
  if (!q.Step()) {
    if (auto st = q.status(); !st.ok()) return st;
    return absl::NotFoundError("no finished bake with this key");
  }
  return ReadJob(q);
}

absl::Status JobStore::DeleteJob(const std::string& job_id) {
  std::lock_guard<std::mutex> lock(mu_);
  Transaction tx(db_);
  if (auto st = tx.Begun(); !st.ok()) return st;
  for (const char* sql : {"DELETE FROM tasks WHERE job_id = ?", "DELETE FROM jobs WHERE id = ?"}) {
    Stmt d(db_, sql);
    d.BindText(1, job_id);
    if (auto st = d.Run(); !st.ok()) return st;
  }
  return tx.Commit();
}

absl::StatusOr<std::array<int64_t, 5>> JobStore::TaskCounts(const std::string& job_id,
                                                            int64_t first_id, int64_t count) {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt q(db_,
         "SELECT state, COUNT(*) FROM tasks WHERE job_id = ? AND task_id >= ? AND task_id < ? "
         "GROUP BY state");
  q.BindText(1, job_id).Bind(2, first_id).Bind(3, first_id + count);
  std::array<int64_t, 5> out{};
  while (q.Step())
    if (q.Int(0) >= 0 && q.Int(0) < 5) out[q.Int(0)] = q.Int(1);
  if (auto st = q.status(); !st.ok()) return st;
  return out;
}

absl::StatusOr<std::map<std::pair<std::string, TaskState>, int64_t>> JobStore::TaskTotals() {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt q(db_, "SELECT kind, state, COUNT(*) FROM tasks WHERE state IN (0, 1) GROUP BY kind, state");
  std::map<std::pair<std::string, TaskState>, int64_t> out;
  while (q.Step()) out[{q.Blob(0), static_cast<TaskState>(q.Int(1))}] = q.Int(2);
  if (auto st = q.status(); !st.ok()) return st;
  return out;
}

absl::StatusOr<std::vector<TaskRecord>> JobStore::TasksRange(const std::string& job_id,
                                                             int64_t first_id, int64_t count) {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt q(db_,
         "SELECT task_id, kind, payload, state, attempt, lease_owner, lease_deadline, result, "
         "done_by, prefer FROM tasks WHERE job_id = ? AND task_id >= ? AND task_id < ? "
         "ORDER BY task_id");
  q.BindText(1, job_id).Bind(2, first_id).Bind(3, first_id + count);
  std::vector<TaskRecord> out;
  while (q.Step()) {
    TaskRecord t;
    t.job_id = job_id;
    t.task_id = q.Int(0);
    t.kind = q.Blob(1);
    t.payload = q.Blob(2);
    t.state = static_cast<TaskState>(q.Int(3));
    t.attempt = static_cast<int>(q.Int(4));
    t.lease_owner = q.Blob(5);
    t.lease_deadline = q.Real(6);
    t.result = q.Blob(7);
    t.done_by = q.Blob(8);
    t.prefer = q.Blob(9);
    out.push_back(std::move(t));
  }
  if (auto st = q.status(); !st.ok()) return st;
  return out;
}

}  // namespace rad
