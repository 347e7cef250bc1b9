#include "worker/serve/worker_loop.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <mutex>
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
#include "rpc/auth.h"
#include "rpc/blob_client.h"
#include "rpc/convert.h"

namespace rad {
namespace fs = std::filesystem;
namespace pb = radiosity::v1;

namespace {

// Sleeps up to `seconds`, waking early when *stop turns true.
void SleepUnlessStopped(double seconds, const std::atomic<bool>* stop) {
  const auto until = std::chrono::steady_clock::now() +
                     std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000));
  while (!*stop && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
}

std::string TaskName(const pb::Task& t) { return absl::StrCat(t.job_id(), "/", t.task_id()); }

std::string SaveTask(const WorkerLoopOptions& o, const pb::Task& t) {
  const fs::path p =
      fs::path(o.cache_dir) / "tasks" / absl::StrCat(t.job_id(), "-", t.task_id(), ".pb");
  std::error_code ec;
  fs::create_directories(p.parent_path(), ec);
  std::ofstream(p, std::ios::binary) << t.SerializeAsString();
  return p.string();
}

struct Session {
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<pb::WorkerService::Stub> workers;
  std::unique_ptr<pb::BlobService::Stub> blobs;
};

// Tells the server a task will not be reported done: it failed here, or (handed_back) this
// worker is stopping before it finished, which re-queues it without using an attempt.
grpc::Status ReportFailure(pb::WorkerService::Stub* stub, grpc::ClientContext* ctx,
                           const std::string& worker_id, const std::string& job_id, int64_t task_id,
                           const std::string& reason, bool handed_back) {
  pb::FailTaskRequest req;
  req.set_worker_id(worker_id);
  req.set_job_id(job_id);
  req.set_task_id(task_id);
  req.set_reason(reason);
  req.set_handed_back(handed_back);
  pb::FailTaskResponse resp;
  return stub->FailTask(ctx, req, &resp);
}

// The tasks this worker holds, shared between the loop and the drain watchdog.
struct InHand {
  std::mutex mu;
  std::condition_variable cv;
  pb::WorkerService::Stub* stub = nullptr;  // the session the tasks were leased on
  std::string worker_id;
  std::vector<std::pair<std::string, int64_t>> tasks;  // (job, task) being computed
  bool reporting = false;    // the loop is reporting them: the watchdog waits
  bool handed_back = false;  // the watchdog handed them back: the loop must not report
  bool done = false;         // the loop returned
};

// After *stop: lets the tasks in hand run for o.drain_seconds, then hands them back (the
// server re-queues them without using an attempt) and ends the process, exit status 0.
void DrainWatchdog(const WorkerLoopOptions& o, const std::atomic<bool>* stop, InHand* h) {
  std::unique_lock<std::mutex> lock(h->mu);
  while (!*stop && !h->done) h->cv.wait_for(lock, std::chrono::milliseconds(50));
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(o.drain_seconds * 1000));
  if (!h->done && !h->tasks.empty())
    spdlog::info("event=draining tasks={} drain_seconds={}", h->tasks.size(), o.drain_seconds);
  while (!h->done &&
         (h->tasks.empty() || h->reporting || std::chrono::steady_clock::now() < deadline))
    h->cv.wait_for(lock, std::chrono::milliseconds(20));
  if (h->done) return;
  h->handed_back = true;
  for (const auto& [job, task] : h->tasks) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    const grpc::Status st =
        ReportFailure(h->stub, &ctx, h->worker_id, job, task,
                      absl::StrCat("worker stopping: still running ", o.drain_seconds,
                                   " s after SIGTERM (--drain-seconds)"),
                      /*handed_back=*/true);
    spdlog::warn("event=handed_back job={} task={} ok={}", job, task, st.ok());
  }
  spdlog::info("event=stopped drain_timeout=true handed_back={}", h->tasks.size());
  spdlog::default_logger()->flush();
  std::_Exit(0);  // the task threads cannot be interrupted (a GL gather runs to its end)
}

Session Open(const WorkerLoopOptions& o) {
  Session s;
  s.channel = MakeChannel(o.server, o.token, o.ca_file, o.tls_name);
  s.workers = pb::WorkerService::NewStub(s.channel);
  s.blobs = pb::BlobService::NewStub(s.channel);
  return s;
}

}  // namespace

absl::Status RunWorkerLoop(const WorkerLoopOptions& o, TaskHandler* handler,
                           std::atomic<bool>* stop) {
  auto cache = BlobStore::Open(o.cache_dir);
  if (!cache.ok()) return cache.status();
  std::unique_ptr<grpc::Server> health;
  if (!o.health_listen.empty()) {
    grpc::EnableDefaultHealthCheckService(true);
    grpc::ServerBuilder b;
    int port = 0;
    b.AddListeningPort(o.health_listen, grpc::InsecureServerCredentials(), &port);
    health = b.BuildAndStart();
    if (!health || (o.health_listen.rfind("unix:", 0) != 0 && port == 0))
      return absl::UnavailableError(
          absl::StrCat("--health-listen ", o.health_listen, ": cannot listen"));
    // "" (liveness) serves while the process runs; "radiosity.v1.Worker" (readiness) only
    // while connected to the server.
    health->GetHealthCheckService()->SetServingStatus("radiosity.v1.Worker", false);
  }
  auto set_ready = [&](bool ready) {
    if (health) health->GetHealthCheckService()->SetServingStatus("radiosity.v1.Worker", ready);
  };

  InHand in_hand;
  std::thread watchdog([&] { DrainWatchdog(o, stop, &in_hand); });

  double backoff = 0.25;
  while (!*stop) {
    Session s = Open(o);
    // Connect: the session lives as long as this stream.
    grpc::ClientContext connect_ctx;
    auto reader = s.workers->Connect(&connect_ctx, o.caps);
    pb::ConnectResponse first;
    if (!reader->Read(&first) || first.worker_id().empty()) {
      const grpc::Status st = reader->Finish();
      if (st.error_code() == grpc::StatusCode::UNAUTHENTICATED ||
          st.error_code() == grpc::StatusCode::INVALID_ARGUMENT)
        spdlog::error("event=connect_refused server={} error=\"{}\"", o.server, st.error_message());
      else
        spdlog::warn("event=connect_failed server={} retry_in={:.2f}s error=\"{}\"", o.server,
                     backoff, st.error_message());
      SleepUnlessStopped(backoff, stop);
      backoff = std::min(backoff * 2, o.max_backoff_seconds);
      continue;
    }
    backoff = 0.25;
    const std::string id = first.worker_id();
    const double lease_seconds = first.lease_seconds() > 0 ? first.lease_seconds() : 30;
    spdlog::info("event=connected server={} worker={} lease_seconds={}", o.server, id,
                 lease_seconds);
    set_ready(true);
    std::atomic<bool> alive{true};
    std::mutex nudge_mu;
    std::condition_variable nudge_cv;
    uint64_t nudges = 0;
    std::thread watcher([&] {
      pb::ConnectResponse more;
      while (reader->Read(&more)) {  // each later message: tasks became available
        std::lock_guard<std::mutex> lock(nudge_mu);
        ++nudges;
        nudge_cv.notify_all();
      }
      alive = false;
      nudge_cv.notify_all();
    });
    std::thread heartbeat([&] {
      while (alive && !*stop) {
        SleepUnlessStopped(lease_seconds / 3, stop);
        if (!alive || *stop) break;
        grpc::ClientContext ctx;
        ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
        pb::HeartbeatRequest req;
        req.set_worker_id(id);
        pb::HeartbeatResponse resp;
        const grpc::Status st = s.workers->Heartbeat(&ctx, req, &resp);
        if (st.error_code() == grpc::StatusCode::NOT_FOUND ||
            st.error_code() == grpc::StatusCode::UNAVAILABLE)
          alive = false;
      }
    });
    BlobFetcher fetch = [&](const BlobDigest& d) -> absl::StatusOr<std::string> {
      return FetchIntoCache(s.blobs.get(), cache->get(), d);
    };

    while (alive && !*stop) {
      uint64_t seen;
      {
        std::lock_guard<std::mutex> lock(nudge_mu);
        seen = nudges;
      }
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
      pb::LeaseTasksRequest lreq;
      lreq.set_worker_id(id);
      lreq.set_max_tasks(std::max(1, o.parallel));
      pb::LeaseTasksResponse leased;
      const grpc::Status st = s.workers->LeaseTasks(&ctx, lreq, &leased);
      if (!st.ok()) {
        spdlog::warn("event=lease_failed worker={} error=\"{}\"", id, st.error_message());
        break;  // reconnect
      }
      if (leased.tasks_size() == 0) {
        // Wait for a nudge (work arrived since the lease call), the retry delay, or stop.
        const auto until = std::chrono::steady_clock::now() +
                           std::chrono::milliseconds(static_cast<int64_t>(
                               1000 * std::clamp(leased.retry_after_seconds(), 0.05, 10.0)));
        std::unique_lock<std::mutex> lock(nudge_mu);
        while (nudges == seen && alive && !*stop && std::chrono::steady_clock::now() < until)
          nudge_cv.wait_for(lock, std::chrono::milliseconds(50));
        continue;
      }
      {
        std::lock_guard<std::mutex> lock(in_hand.mu);
        in_hand.stub = s.workers.get();
        in_hand.worker_id = id;
        in_hand.tasks.clear();
        for (const pb::Task& t : leased.tasks())
          in_hand.tasks.emplace_back(t.job_id(), t.task_id());
      }
      // Cleared whichever way this iteration ends (reported, or the session broke).
      auto release = [&in_hand] {
        std::lock_guard<std::mutex> lock(in_hand.mu);
        in_hand.tasks.clear();
        in_hand.reporting = false;
        in_hand.cv.notify_all();
      };
      // Run the leased tasks (in parallel up to o.parallel); report them together.
      std::vector<absl::StatusOr<std::string>> results(leased.tasks_size(),
                                                       absl::UnknownError("not run"));
      std::vector<double> seconds(leased.tasks_size(), 0);
      std::vector<std::string> task_files(leased.tasks_size());
      std::vector<std::thread> threads;
      for (int i = 0; i < leased.tasks_size(); ++i) {
        auto run = [&, i] {
          const pb::Task& t = leased.tasks(i);
          const std::string& file = task_files[i] = SaveTask(o, t);
          SetCrashContext(absl::StrCat("while running task ", TaskName(t),
                                       "; rerun that task alone with:\n  ", o.program,
                                       " run-task --server ", o.server, " --task ", file, "\n"));
          const auto t0 = std::chrono::steady_clock::now();
          results[i] = handler->Run(t, fetch);
          seconds[i] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          if (results[i].ok()) {
            std::error_code ec;
            fs::remove(file, ec);
          }
        };
        if (leased.tasks_size() == 1) {
          run();
        } else {
          threads.emplace_back(run);
        }
      }
      for (std::thread& t : threads) t.join();
      SetCrashContext("");
      {
        std::unique_lock<std::mutex> lock(in_hand.mu);
        // Handed back by the watchdog, which is ending the process: report nothing.
        while (in_hand.handed_back) in_hand.cv.wait(lock);
        in_hand.reporting = true;
      }
      pb::CompleteTasksRequest creq;
      creq.set_worker_id(id);
      for (int i = 0; i < leased.tasks_size(); ++i) {
        const pb::Task& t = leased.tasks(i);
        if (results[i].ok()) {
          pb::TaskOutcome* out = creq.add_outcomes();
          out->set_job_id(t.job_id());
          out->set_task_id(t.task_id());
          out->set_result(*results[i]);
          spdlog::info("event=task_done job={} task={} attempt={} seconds={:.3f}", t.job_id(),
                       t.task_id(), t.attempt(), seconds[i]);
          continue;
        }
        spdlog::warn(
            "event=task_failed job={} task={} error=\"{}\" reproduce=\"{} run-task "
            "--server {} --task {}\"",
            t.job_id(), t.task_id(), std::string(results[i].status().message()), o.program,
            o.server, task_files[i]);
        grpc::ClientContext fctx;
        (void)ReportFailure(s.workers.get(), &fctx, id, t.job_id(), t.task_id(),
                            std::string(results[i].status().message()), /*handed_back=*/false);
      }
      if (creq.outcomes_size() > 0) {
        grpc::ClientContext cctx;
        cctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
        pb::CompleteTasksResponse cresp;
        const grpc::Status cst = s.workers->CompleteTasks(&cctx, creq, &cresp);
        if (!cst.ok()) {
          spdlog::warn("event=complete_failed worker={} error=\"{}\"", id, cst.error_message());
          release();
          break;
        }
      }
      release();
      (*cache)->EvictToBudget(o.cache_bytes);
    }
    set_ready(false);
    alive = false;
    connect_ctx.TryCancel();
    watcher.join();
    heartbeat.join();
    (void)reader->Finish();
    if (!*stop) {
      spdlog::warn("event=disconnected server={} worker={} retry_in={:.2f}s", o.server, id,
                   backoff);
      SleepUnlessStopped(backoff, stop);
    }
  }
  {
    std::lock_guard<std::mutex> lock(in_hand.mu);
    in_hand.done = true;
    in_hand.cv.notify_all();
  }
  watchdog.join();
  spdlog::info("event=stopped");
  if (health) health->Shutdown(std::chrono::system_clock::now());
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
  Session s = Open(o);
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
