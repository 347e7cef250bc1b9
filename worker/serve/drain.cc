#include "worker/serve/drain.h"

#include <chrono>
#include <cstdlib>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"

namespace rad {
namespace pb = radiosity::v1;

grpc::Status ReportFailure(pb::WorkerService::Stub* stub, grpc::ClientContext* ctx,
                           const std::string& worker_id, const std::string& session,
                           const std::string& job_id, int64_t task_id, const std::string& reason,
                           bool handed_back) {
  pb::FailTaskRequest req;
  req.set_worker_id(worker_id);
  req.set_session(session);
  req.set_job_id(job_id);
  req.set_task_id(task_id);
  req.set_reason(reason);
  req.set_handed_back(handed_back);
  pb::FailTaskResponse resp;
  return stub->FailTask(ctx, req, &resp);
}

DrainGuard::DrainGuard(double drain_seconds, const std::atomic<bool>* stop)
    : drain_seconds_(drain_seconds), stop_(stop) {
  watchdog_ = std::thread([this] { Watch(); });
}

DrainGuard::~DrainGuard() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    done_ = true;
    cv_.notify_all();
  }
  watchdog_.join();
}

void DrainGuard::Hold(pb::WorkerService::Stub* stub, const std::string& worker_id,
                      const std::string& session,
                      std::vector<std::pair<std::string, int64_t>> tasks) {
  std::lock_guard<std::mutex> lock(mu_);
  stub_ = stub;
  worker_id_ = worker_id;
  session_ = session;
  tasks_ = std::move(tasks);
}

void DrainGuard::BeginReport() {
  std::unique_lock<std::mutex> lock(mu_);
  // Handed back by the watchdog, which is ending the process: report nothing.
  while (handed_back_) cv_.wait(lock);
  reporting_ = true;
}

void DrainGuard::Release() {
  std::lock_guard<std::mutex> lock(mu_);
  tasks_.clear();
  reporting_ = false;
  cv_.notify_all();
}

void DrainGuard::Watch() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!*stop_ && !done_) cv_.wait_for(lock, std::chrono::milliseconds(50));
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(drain_seconds_ * 1000));
  if (!done_ && !tasks_.empty())
    spdlog::info("event=draining tasks={} drain_seconds={}", tasks_.size(), drain_seconds_);
  while (!done_ && (tasks_.empty() || reporting_ || std::chrono::steady_clock::now() < deadline))
    cv_.wait_for(lock, std::chrono::milliseconds(20));
  if (done_) return;
  handed_back_ = true;
  for (const auto& [job, task] : tasks_) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    const grpc::Status st =
        ReportFailure(stub_, &ctx, worker_id_, session_, job, task,
                      absl::StrCat("worker stopping: still running ", drain_seconds_,
                                   " s after SIGTERM (--drain-seconds)"),
                      /*handed_back=*/true);
    spdlog::warn("event=handed_back job={} task={} ok={}", job, task, st.ok());
  }
  spdlog::info("event=stopped drain_timeout=true handed_back={}", tasks_.size());
  spdlog::default_logger()->flush();
  std::_Exit(0);  // the task threads cannot be interrupted (a GL gather runs to its end)
}

}  // namespace rad
