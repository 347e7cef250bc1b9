#include "worker/serve/worker_session.h"

#include <chrono>

#include <spdlog/spdlog.h>

#include "rpc/auth.h"

namespace rad {
namespace pb = radiosity::v1;

ServerStubs ServerStubs::Open(const WorkerLoopOptions& o) {
  ServerStubs s;
  s.channel = MakeChannel(o.server, o.token, o.ca_pem, o.tls_name);
  s.workers = pb::WorkerService::NewStub(s.channel);
  s.blobs = pb::BlobService::NewStub(s.channel);
  return s;
}

std::unique_ptr<WorkerSession> WorkerSession::Connect(const WorkerLoopOptions& o,
                                                      const std::atomic<bool>* stop,
                                                      grpc::Status* error) {
  std::unique_ptr<WorkerSession> s(new WorkerSession(o, stop));
  s->stubs_ = ServerStubs::Open(o);
  s->reader_ = s->stubs_.workers->Connect(&s->connect_ctx_, o.caps);
  pb::ConnectResponse first;
  if (!s->reader_->Read(&first) || first.worker_id().empty()) {
    *error = s->reader_->Finish();
    s->reader_.reset();
    return nullptr;
  }
  s->id_ = first.worker_id();
  s->secret_ = first.session();
  s->lease_seconds_ = first.lease_seconds() > 0 ? first.lease_seconds() : 30;
  spdlog::info("event=connected server={} worker={} lease_seconds={}", o.server, s->id_,
               s->lease_seconds_);
  s->watcher_ = std::thread([p = s.get()] { p->ReadNudges(); });
  s->heartbeat_ = std::thread([p = s.get()] { p->Heartbeats(); });
  return s;
}

WorkerSession::~WorkerSession() {
  alive_ = false;
  connect_ctx_.TryCancel();
  if (watcher_.joinable()) watcher_.join();
  if (heartbeat_.joinable()) heartbeat_.join();
  if (reader_) (void)reader_->Finish();
}

void WorkerSession::ReadNudges() {
  pb::ConnectResponse more;
  while (reader_->Read(&more)) {  // each later message: tasks became available
    std::lock_guard<std::mutex> lock(mu_);
    ++nudges_;
    nudge_cv_.notify_all();
  }
  alive_ = false;
  nudge_cv_.notify_all();
}

void WorkerSession::Heartbeats() {
  while (alive_ && !*stop_) {
    // Every lease_seconds / 3, waking early when the session ends (so it is joined at once).
    const auto until = std::chrono::steady_clock::now() +
                       std::chrono::milliseconds(static_cast<int64_t>(lease_seconds_ * 1000 / 3));
    while (alive_ && !*stop_ && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!alive_ || *stop_) break;
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    pb::HeartbeatRequest req;
    req.set_worker_id(id_);
    req.set_session(secret_);
    pb::HeartbeatResponse resp;
    const grpc::Status st = stubs_.workers->Heartbeat(&ctx, req, &resp);
    if (st.error_code() == grpc::StatusCode::NOT_FOUND ||
        st.error_code() == grpc::StatusCode::PERMISSION_DENIED ||
        st.error_code() == grpc::StatusCode::UNAVAILABLE)
      alive_ = false;
  }
}

uint64_t WorkerSession::nudges() const {
  std::lock_guard<std::mutex> lock(mu_);
  return nudges_;
}

void WorkerSession::WaitForNudge(uint64_t seen, double seconds) {
  const auto until = std::chrono::steady_clock::now() +
                     std::chrono::milliseconds(static_cast<int64_t>(1000 * seconds));
  std::unique_lock<std::mutex> lock(mu_);
  while (nudges_ == seen && alive_ && !*stop_ && std::chrono::steady_clock::now() < until)
    nudge_cv_.wait_for(lock, std::chrono::milliseconds(50));
}

}  // namespace rad
