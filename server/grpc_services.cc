#include "server/grpc_services.h"

#include <atomic>
#include <fstream>
#include <mutex>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>

#include "absl/strings/str_cat.h"
#include "core/util/file_util.h"
#include "rpc/convert.h"
#include "rpc/grpc_status.h"

namespace rad {
namespace pb = radiosity::v1;

namespace {

grpc::ServerUnaryReactor* Done(grpc::CallbackServerContext* ctx, const grpc::Status& st) {
  grpc::ServerUnaryReactor* r = ctx->DefaultReactor();
  r->Finish(st);
  return r;
}

// A worker's session: open until the worker goes away; then its leases are released.
class ConnectReactor final : public grpc::ServerWriteReactor<pb::ConnectResponse> {
 public:
  ConnectReactor(RenderService* s, const Authorizer* auth, grpc::CallbackServerContext* ctx,
                 const pb::ConnectRequest* req)
      : s_(s) {
    if (grpc::Status a = auth->Check(*ctx, Role::kWorker); !a.ok()) {
      FinishOnce(a);
      return;
    }
    auto session = s_->workers()->Connect(*req);
    if (!session.ok()) {
      FinishOnce(ToGrpc(session.status()));
      return;
    }
    id_ = session->id;
    first_.set_worker_id(id_);
    first_.set_session(session->secret);
    first_.set_lease_seconds(s_->options().lease_seconds);
    writing_ = true;
    StartWrite(&first_);
    listener_ = s_->workers()->AddWorkListener([this] { Nudge(); });
  }
  void OnWriteDone(bool ok) override {
    if (!ok) {
      FinishOnce(grpc::Status(grpc::StatusCode::CANCELLED, "worker went away"));
      return;
    }
    // The stream stays open (its end is the worker's end); later messages are nudges.
    std::lock_guard<std::mutex> lock(mu_);
    writing_ = false;
    if (pending_ && !finished_) {
      pending_ = false;
      writing_ = true;
      StartWrite(&nudge_);
    }
  }
  void OnCancel() override { FinishOnce(grpc::Status(grpc::StatusCode::CANCELLED, "ended")); }
  void OnDone() override {
    if (listener_ > 0) s_->workers()->RemoveWorkListener(listener_);
    if (!id_.empty()) s_->workers()->Disconnect(id_);
    delete this;
  }

 private:
  // Tasks became available: tell the worker (one message in flight at a time).
  void Nudge() {
    std::lock_guard<std::mutex> lock(mu_);
    if (finished_) return;
    if (writing_) {
      pending_ = true;
      return;
    }
    writing_ = true;
    StartWrite(&nudge_);
  }
  void FinishOnce(const grpc::Status& st) {
    std::lock_guard<std::mutex> lock(mu_);
    if (finished_) return;
    finished_ = true;
    Finish(st);
  }
  RenderService* s_;
  std::string id_;
  pb::ConnectResponse first_, nudge_;
  std::mutex mu_;
  bool finished_ = false, writing_ = false, pending_ = false;
  int listener_ = 0;
};

}  // namespace

// --- JobService ---

grpc::Status JobServiceImpl::SubmitJob(grpc::ServerContext* ctx, const pb::SubmitJobRequest* req,
                                       pb::Job* resp) {
  if (grpc::Status a = auth_->Check(*ctx, Role::kClient); !a.ok()) return a;
  auto j = s_->Submit(*req);
  if (!j.ok()) return ToGrpc(j.status());
  *resp = *j;
  return grpc::Status::OK;
}

grpc::Status JobServiceImpl::GetJob(grpc::ServerContext* ctx, const pb::GetJobRequest* req,
                                    pb::Job* resp) {
  if (grpc::Status a = auth_->Check(*ctx, Role::kClient); !a.ok()) return a;
  auto j = s_->GetJob(req->job_id());
  if (!j.ok()) return ToGrpc(j.status());
  *resp = *j;
  return grpc::Status::OK;
}

grpc::Status JobServiceImpl::ListJobs(grpc::ServerContext* ctx, const pb::ListJobsRequest* req,
                                      pb::ListJobsResponse* resp) {
  if (grpc::Status a = auth_->Check(*ctx, Role::kClient); !a.ok()) return a;
  std::set<pb::JobState> states;
  for (int s : req->states()) states.insert(static_cast<pb::JobState>(s));
  auto jobs = s_->ListJobs(states);
  if (!jobs.ok()) return ToGrpc(jobs.status());
  for (pb::Job& j : *jobs) *resp->add_jobs() = std::move(j);
  return grpc::Status::OK;
}

grpc::Status JobServiceImpl::CancelJob(grpc::ServerContext* ctx, const pb::CancelJobRequest* req,
                                       pb::Job* resp) {
  if (grpc::Status a = auth_->Check(*ctx, Role::kClient); !a.ok()) return a;
  auto j = s_->Cancel(req->job_id());
  if (!j.ok()) return ToGrpc(j.status());
  *resp = *j;
  return grpc::Status::OK;
}

grpc::Status JobServiceImpl::WatchJob(grpc::ServerContext* ctx, const pb::WatchJobRequest* req,
                                      grpc::ServerWriter<pb::JobEvent>* writer) {
  if (grpc::Status a = auth_->Check(*ctx, Role::kClient); !a.ok()) return a;
  return ToGrpc(s_->WatchJob(
      req->job_id(),
      [&](const pb::Job& j) {
        pb::JobEvent ev;
        *ev.mutable_job() = j;
        return Timed(watchdog_, ctx, [&] { return writer->Write(ev); });
      },
      [&] { return ctx->IsCancelled(); }));
}

grpc::Status JobServiceImpl::ListWorkers(grpc::ServerContext* ctx, const pb::ListWorkersRequest*,
                                         pb::ListWorkersResponse* resp) {
  if (grpc::Status a = auth_->Check(*ctx, Role::kClient); !a.ok()) return a;
  for (pb::WorkerInfo& w : s_->Workers()) *resp->add_workers() = std::move(w);
  return grpc::Status::OK;
}

// --- WorkerService ---

grpc::ServerWriteReactor<pb::ConnectResponse>* WorkerServiceImpl::Connect(
    grpc::CallbackServerContext* ctx, const pb::ConnectRequest* req) {
  return new ConnectReactor(s_, auth_, ctx, req);
}

grpc::Status WorkerServiceImpl::Check(const grpc::CallbackServerContext& ctx,
                                      const std::string& worker_id,
                                      const std::string& session) const {
  if (grpc::Status a = auth_->Check(ctx, Role::kWorker); !a.ok()) return a;
  return ToGrpc(s_->workers()->CheckSession(worker_id, session));
}

grpc::ServerUnaryReactor* WorkerServiceImpl::LeaseTasks(grpc::CallbackServerContext* ctx,
                                                        const pb::LeaseTasksRequest* req,
                                                        pb::LeaseTasksResponse* resp) {
  if (grpc::Status a = Check(*ctx, req->worker_id(), req->session()); !a.ok()) return Done(ctx, a);
  auto tasks = s_->workers()->Lease(req->worker_id(), req->max_tasks());
  if (!tasks.ok()) return Done(ctx, ToGrpc(tasks.status()));
  for (pb::Task& t : *tasks) *resp->add_tasks() = std::move(t);
  // Idle workers are nudged over their Connect stream when work arrives; the retry delay is
  // only the fallback.
  resp->set_retry_after_seconds(resp->tasks_size() ? 0.0 : 2.0);
  return Done(ctx, grpc::Status::OK);
}

grpc::ServerUnaryReactor* WorkerServiceImpl::Heartbeat(grpc::CallbackServerContext* ctx,
                                                       const pb::HeartbeatRequest* req,
                                                       pb::HeartbeatResponse* resp) {
  if (grpc::Status a = Check(*ctx, req->worker_id(), req->session()); !a.ok()) return Done(ctx, a);
  auto n = s_->workers()->Heartbeat(req->worker_id());
  if (!n.ok()) return Done(ctx, ToGrpc(n.status()));
  resp->set_leased_tasks(*n);
  return Done(ctx, grpc::Status::OK);
}

grpc::ServerUnaryReactor* WorkerServiceImpl::CompleteTasks(grpc::CallbackServerContext* ctx,
                                                           const pb::CompleteTasksRequest* req,
                                                           pb::CompleteTasksResponse* resp) {
  if (grpc::Status a = Check(*ctx, req->worker_id(), req->session()); !a.ok()) return Done(ctx, a);
  if (req->outcomes_size() > 256)
    return Done(ctx,
                grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "outcomes: at most 256 per call"));
  std::vector<JobStore::Completion> done;
  done.reserve(req->outcomes_size());
  for (const pb::TaskOutcome& o : req->outcomes())
    done.push_back({o.job_id(), o.task_id(), req->worker_id(), o.result()});
  auto accepted = s_->workers()->Complete(req->worker_id(), done);
  if (!accepted.ok()) return Done(ctx, ToGrpc(accepted.status()));
  for (bool a : *accepted) resp->add_accepted(a);
  return Done(ctx, grpc::Status::OK);
}

grpc::ServerUnaryReactor* WorkerServiceImpl::FailTask(grpc::CallbackServerContext* ctx,
                                                      const pb::FailTaskRequest* req,
                                                      pb::FailTaskResponse*) {
  if (grpc::Status a = Check(*ctx, req->worker_id(), req->session()); !a.ok()) return Done(ctx, a);
  return Done(ctx, ToGrpc(s_->workers()->Fail(req->worker_id(), req->job_id(), req->task_id(),
                                              req->reason(), req->handed_back())));
}

// --- Server ---

absl::StatusOr<std::unique_ptr<RpcServer>> RpcServer::Start(RenderService* s,
                                                            const ServerEndpoints& ep,
                                                            std::unique_ptr<Authorizer> auth,
                                                            std::string* bound) {
  auto out = std::make_unique<RpcServer>();
  out->auth_ = std::move(auth);
  out->watchdog_ = std::make_unique<StreamWatchdog>(ep.stream_stall_seconds);
  BlobServiceImpl::Options bo;
  bo.max_client_bytes_per_day = ep.max_client_upload_bytes;
  out->blobs_ =
      std::make_unique<BlobServiceImpl>(s->blobs(), out->auth_.get(), bo, out->watchdog_.get());
  out->jobs_ = std::make_unique<JobServiceImpl>(s, out->auth_.get(), out->watchdog_.get());
  out->workers_ = std::make_unique<WorkerServiceImpl>(s, out->auth_.get());
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder b;
  std::shared_ptr<grpc::ServerCredentials> creds;
  if (!ep.tls_cert_file.empty()) {
    grpc::SslServerCredentialsOptions o;
    o.pem_key_cert_pairs.push_back({ReadFileBytes(ep.tls_key_file).value_or(""),
                                    ReadFileBytes(ep.tls_cert_file).value_or("")});
    if (o.pem_key_cert_pairs[0].private_key.empty() || o.pem_key_cert_pairs[0].cert_chain.empty())
      return absl::InvalidArgumentError(absl::StrCat("--tls-cert/--tls-key: cannot read ",
                                                     ep.tls_cert_file, " or ", ep.tls_key_file));
    creds = grpc::SslServerCredentials(o);
  } else {
    creds = grpc::InsecureServerCredentials();
  }
  int port = 0;
  b.AddListeningPort(ep.listen, creds, &port);
  b.RegisterService(out->blobs_.get());
  b.RegisterService(out->jobs_.get());
  b.RegisterService(out->workers_.get());
  b.SetMaxReceiveMessageSize(64 << 20);
  b.SetMaxSendMessageSize(64 << 20);
  grpc::ResourceQuota quota("rad-server");
  quota.SetMaxThreads(ep.max_threads);
  b.SetResourceQuota(quota);
  // Dead peers (a worker's host gone without closing its connection) are noticed within
  // about 15 s: keepalive pings every 10 s, 5 s to answer.
  b.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, 10000);
  b.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 5000);
  b.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  b.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  b.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 5000);
  out->server_ = b.BuildAndStart();
  if (!out->server_ || (ep.listen.rfind("unix:", 0) != 0 && port == 0))
    return absl::UnavailableError(absl::StrCat("cannot listen on ", ep.listen));
  if (ep.listen.rfind("unix:", 0) == 0) {
    *bound = ep.listen;
  } else {
    const size_t colon = ep.listen.rfind(':');
    *bound = absl::StrCat(ep.listen.substr(0, colon), ":", port);
  }
  return out;
}

void RpcServer::Shutdown(double grace_seconds) {
  if (!server_) return;
  server_->Shutdown(std::chrono::system_clock::now() +
                    std::chrono::milliseconds(static_cast<int64_t>(grace_seconds * 1000)));
  server_->Wait();
}

}  // namespace rad
