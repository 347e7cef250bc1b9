#include "worker/serve/worker_loop.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "core/scene/scene_files.h"
#include "core/util/crash.h"
#include "core/util/file_util.h"
#include "radiosity/v1/blob.grpc.pb.h"
#include "radiosity/v1/worker.grpc.pb.h"
#include "rpc/blob_client.h"
#include "rpc/convert.h"
#include "worker/serve/drain.h"
#include "worker/serve/worker_session.h"

namespace rad {
namespace fs = std::filesystem;
namespace pb = radiosity::v1;

namespace {

std::string TaskName(const pb::Task& t) { return absl::StrCat(t.job_id(), "/", t.task_id()); }

std::string SaveTask(const WorkerLoopOptions& o, const pb::Task& t) {
  const fs::path p =
      fs::path(o.cache_dir) / "tasks" / absl::StrCat(t.job_id(), "-", t.task_id(), ".pb");
  std::error_code ec;
  fs::create_directories(p.parent_path(), ec);
  std::ofstream(p, std::ios::binary) << t.SerializeAsString();
  return p.string();
}

// Sleeps up to `seconds`, waking early when *stop turns true.
void SleepUnlessStopped(double seconds, const std::atomic<bool>* stop) {
  const auto until = std::chrono::steady_clock::now() +
                     std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000));
  while (!*stop && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
}

// The optional gRPC health service for container probes: "" (liveness) serves while the
// process runs; "radiosity.v1.Worker" (readiness) only while connected to the server.
class HealthServer {
 public:
  absl::Status Start(const std::string& listen) {
    if (listen.empty()) return absl::OkStatus();
    grpc::EnableDefaultHealthCheckService(true);
    grpc::ServerBuilder b;
    int port = 0;
    b.AddListeningPort(listen, grpc::InsecureServerCredentials(), &port);
    server_ = b.BuildAndStart();
    if (!server_ || (listen.rfind("unix:", 0) != 0 && port == 0))
      return absl::UnavailableError(absl::StrCat("--health-listen ", listen, ": cannot listen"));
    SetReady(false);
    return absl::OkStatus();
  }
  void SetReady(bool ready) {
    if (server_) server_->GetHealthCheckService()->SetServingStatus("radiosity.v1.Worker", ready);
  }
  ~HealthServer() {
    if (server_) server_->Shutdown(std::chrono::system_clock::now());
  }

 private:
  std::unique_ptr<grpc::Server> server_;
};

struct TaskRun {
  absl::StatusOr<std::string> result = absl::UnknownError("not run");
  double seconds = 0;
  std::string file;  // the saved task (kept when it failed, for run-task)
};

// Runs the leased tasks (in parallel when there are several); a crash prints how to rerun
// the task that was running.
std::vector<TaskRun> RunTasks(const WorkerLoopOptions& o, const pb::LeaseTasksResponse& leased,
                              TaskHandler* handler, const BlobFetcher& fetch) {
  std::vector<TaskRun> runs(leased.tasks_size());
  auto run = [&](int i) {
    const pb::Task& t = leased.tasks(i);
    TaskRun& r = runs[i];
    r.file = SaveTask(o, t);
    SetCrashContext(absl::StrCat("while running task ", TaskName(t),
                                 "; rerun that task alone with:\n  ", o.program,
                                 " run-task --server ", o.server, " --task ", r.file, "\n"));
    const auto t0 = std::chrono::steady_clock::now();
    r.result = handler->Run(t, fetch);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (r.result.ok()) {
      std::error_code ec;
      fs::remove(r.file, ec);
    }
  };
  if (leased.tasks_size() == 1) {
    run(0);
  } else {
    std::vector<std::thread> threads;
    for (int i = 0; i < leased.tasks_size(); ++i) threads.emplace_back(run, i);
    for (std::thread& t : threads) t.join();
  }
  SetCrashContext("");
  return runs;
}

}  // namespace

std::vector<pb::CompleteTasksRequest> PackCompletions(std::vector<pb::TaskOutcome> outcomes,
                                                      const std::string& worker_id,
                                                      const std::string& session, size_t max_bytes,
                                                      int max_outcomes) {
  std::vector<pb::CompleteTasksRequest> calls;
  size_t bytes = 0;
  for (pb::TaskOutcome& o : outcomes) {
    // The outcome's bytes in the request: its own plus the field's tag and length (<= 11).
    const size_t size = o.ByteSizeLong() + 11;
    if (calls.empty() || calls.back().outcomes_size() >= max_outcomes ||
        (calls.back().outcomes_size() > 0 && bytes + size > max_bytes)) {
      calls.emplace_back();
      calls.back().set_worker_id(worker_id);
      calls.back().set_session(session);
      bytes = calls.back().ByteSizeLong();
    }
    bytes += size;
    *calls.back().add_outcomes() = std::move(o);
  }
  return calls;
}

namespace {

// Reports failures one by one and results in CompleteTasks calls split by size. False when the
// server did not take the results (the session is broken: reconnect).
bool ReportTasks(const WorkerLoopOptions& o, WorkerSession* session,
                 const pb::LeaseTasksResponse& leased, const std::vector<TaskRun>& runs) {
  std::vector<pb::TaskOutcome> done;
  for (int i = 0; i < leased.tasks_size(); ++i) {
    const pb::Task& t = leased.tasks(i);
    const TaskRun& r = runs[i];
    if (r.result.ok()) {
      pb::TaskOutcome& out = done.emplace_back();
      out.set_job_id(t.job_id());
      out.set_task_id(t.task_id());
      out.set_result(*r.result);
      spdlog::info("event=task_done job={} task={} attempt={} seconds={:.3f}", t.job_id(),
                   t.task_id(), t.attempt(), r.seconds);
      continue;
    }
    spdlog::warn(
        "event=task_failed job={} task={} error=\"{}\" reproduce=\"{} run-task "
        "--server {} --task {}\"",
        t.job_id(), t.task_id(), std::string(r.result.status().message()), o.program, o.server,
        r.file);
    grpc::ClientContext fctx;
    (void)ReportFailure(session->workers(), &fctx, session->id(), session->secret(), t.job_id(),
                        t.task_id(), std::string(r.result.status().message()),
                        /*handed_back=*/false);
  }
  const std::vector<pb::CompleteTasksRequest> calls =
      PackCompletions(std::move(done), session->id(), session->secret());
  for (const pb::CompleteTasksRequest& creq : calls) {
    grpc::ClientContext cctx;
    cctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    pb::CompleteTasksResponse cresp;
    const grpc::Status cst = session->workers()->CompleteTasks(&cctx, creq, &cresp);
    if (!cst.ok()) {
      spdlog::warn("event=complete_failed worker={} outcomes={} error=\"{}\"", session->id(),
                   creq.outcomes_size(), cst.error_message());
      return false;
    }
  }
  return true;
}

// Leases and runs tasks until the session ends or *stop. Returns when it should reconnect.
void ServeSession(const WorkerLoopOptions& o, WorkerSession* session, TaskHandler* handler,
                  BlobStore* cache, DrainGuard* drain, const std::atomic<bool>* stop) {
  BlobFetcher fetch = [&](const BlobDigest& d) -> absl::StatusOr<std::string> {
    return FetchIntoCache(session->blobs(), cache, d);
  };
  while (session->alive() && !*stop) {
    const uint64_t seen = session->nudges();
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    pb::LeaseTasksRequest lreq;
    lreq.set_worker_id(session->id());
    lreq.set_session(session->secret());
    lreq.set_max_tasks(std::max(1, o.parallel));
    pb::LeaseTasksResponse leased;
    const grpc::Status st = session->workers()->LeaseTasks(&ctx, lreq, &leased);
    if (!st.ok()) {
      spdlog::warn("event=lease_failed worker={} error=\"{}\"", session->id(), st.error_message());
      return;  // reconnect
    }
    if (leased.tasks_size() == 0) {
      // Wait for a nudge (work arrived since the lease call), the retry delay, or stop.
      session->WaitForNudge(seen, std::clamp(leased.retry_after_seconds(), 0.05, 10.0));
      continue;
    }
    std::vector<std::pair<std::string, int64_t>> held;
    for (const pb::Task& t : leased.tasks()) held.emplace_back(t.job_id(), t.task_id());
    drain->Hold(session->workers(), session->id(), session->secret(), std::move(held));
    const std::vector<TaskRun> runs = RunTasks(o, leased, handler, fetch);
    drain->BeginReport();
    const bool reported = ReportTasks(o, session, leased, runs);
    drain->Release();
    if (!reported) return;
    cache->EvictToBudget(o.cache_bytes);
  }
}

}  // namespace

absl::Status RunWorkerLoop(const WorkerLoopOptions& o, TaskHandler* handler,
                           std::atomic<bool>* stop) {
  auto cache = BlobStore::Open(o.cache_dir);
  if (!cache.ok()) return cache.status();
  HealthServer health;
  if (auto st = health.Start(o.health_listen); !st.ok()) return st;
  {
    DrainGuard drain(o.drain_seconds, stop);
    double backoff = 0.25;
    while (!*stop) {
      grpc::Status error;
      std::unique_ptr<WorkerSession> session = WorkerSession::Connect(o, stop, &error);
      if (!session) {
        if (error.error_code() == grpc::StatusCode::UNAUTHENTICATED ||
            error.error_code() == grpc::StatusCode::INVALID_ARGUMENT ||
            error.error_code() == grpc::StatusCode::FAILED_PRECONDITION)
          spdlog::error("event=connect_refused server={} error=\"{}\"", o.server,
                        error.error_message());
        else
          spdlog::warn("event=connect_failed server={} retry_in={:.2f}s error=\"{}\"", o.server,
                       backoff, error.error_message());
        SleepUnlessStopped(backoff, stop);
        backoff = std::min(backoff * 2, o.max_backoff_seconds);
        continue;
      }
      backoff = 0.25;
      health.SetReady(true);
      ServeSession(o, session.get(), handler, cache->get(), &drain, stop);
      health.SetReady(false);
      const std::string id = session->id();
      session.reset();  // ends the Connect stream, joins its threads
      if (!*stop) {
        spdlog::warn("event=disconnected server={} worker={} retry_in={:.2f}s", o.server, id,
                     backoff);
        SleepUnlessStopped(backoff, stop);
      }
    }
  }  // the drain watchdog ends here
  spdlog::info("event=stopped");
  return absl::OkStatus();
}

absl::Status MaterializeFiles(const google::protobuf::RepeatedPtrField<pb::SceneFile>& files,
                              const BlobFetcher& fetch, const std::string& dir) {
  for (int i = 0; i < files.size(); ++i) {
    const pb::SceneFile& f = files[i];
    if (auto st = ValidateSceneFileName(f.name(), absl::StrCat("files[", i, "].name")); !st.ok())
      return st;
    const fs::path dest = fs::path(dir) / f.name();
    std::error_code ec;
    if (fs::exists(dest, ec)) continue;
    auto src = fetch(FromProto(f.digest()));
    if (!src.ok()) return src.status();
    fs::create_directories(dest.parent_path(), ec);
    const fs::path tmp = dest.string() + ".part";
    fs::remove(tmp, ec);
    ec.clear();
    fs::create_hard_link(*src, tmp, ec);
    if (ec) {
      ec.clear();
      fs::copy_file(*src, tmp, fs::copy_options::overwrite_existing, ec);
    }
    if (!ec) fs::rename(tmp, dest, ec);
    if (ec) return absl::InternalError(absl::StrCat(dest.string(), ": ", ec.message()));
  }
  return absl::OkStatus();
}

absl::Status RunSavedTask(const WorkerLoopOptions& o, const std::string& task_file,
                          TaskHandler* handler) {
  auto bytes = ReadFileBytes(task_file);
  if (!bytes.ok()) return bytes.status();
  pb::Task task;
  if (!task.ParseFromString(*bytes))
    return absl::InvalidArgumentError(absl::StrCat(task_file, ": not a radiosity.v1.Task"));
  auto cache = BlobStore::Open(o.cache_dir);
  if (!cache.ok()) return cache.status();
  ServerStubs s = ServerStubs::Open(o);
  BlobFetcher fetch = [&](const BlobDigest& d) -> absl::StatusOr<std::string> {
    return FetchIntoCache(s.blobs.get(), cache->get(), d);
  };
  const auto t0 = std::chrono::steady_clock::now();
  auto result = handler->Run(task, fetch);
  if (!result.ok()) return result.status();
  std::printf("task %s: ok, %zu result bytes, %.3f s\n", TaskName(task).c_str(), result->size(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return absl::OkStatus();
}

}  // namespace rad
