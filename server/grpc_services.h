// The RPC layer of rad-server: radiosity.v1.JobService (sync) and radiosity.v1.WorkerService
// (callback API, so a connected worker's Connect stream holds no thread) over a
// RenderService, plus the server builder with health checking and reflection. Status codes
// follow the contracts in proto/radiosity/v1/*.proto.
#pragma once

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "radiosity/v1/job.grpc.pb.h"
#include "radiosity/v1/worker.grpc.pb.h"
#include "rpc/auth.h"
#include "server/blob_service.h"
#include "server/render_service.h"
#include "server/stream_watchdog.h"

namespace rad {

class JobServiceImpl final : public radiosity::v1::JobService::Service {
 public:
  JobServiceImpl(RenderService* s, const Authorizer* auth, StreamWatchdog* watchdog = nullptr)
      : s_(s), auth_(auth), watchdog_(watchdog) {}
  grpc::Status SubmitJob(grpc::ServerContext*, const radiosity::v1::SubmitJobRequest*,
                         radiosity::v1::Job*) override;
  grpc::Status GetJob(grpc::ServerContext*, const radiosity::v1::GetJobRequest*,
                      radiosity::v1::Job*) override;
  grpc::Status ListJobs(grpc::ServerContext*, const radiosity::v1::ListJobsRequest*,
                        radiosity::v1::ListJobsResponse*) override;
  grpc::Status CancelJob(grpc::ServerContext*, const radiosity::v1::CancelJobRequest*,
                         radiosity::v1::Job*) override;
  grpc::Status WatchJob(grpc::ServerContext*, const radiosity::v1::WatchJobRequest*,
                        grpc::ServerWriter<radiosity::v1::JobEvent>*) override;
  grpc::Status ListWorkers(grpc::ServerContext*, const radiosity::v1::ListWorkersRequest*,
                           radiosity::v1::ListWorkersResponse*) override;

 private:
  RenderService* s_;
  const Authorizer* auth_;
  StreamWatchdog* watchdog_;
};

class WorkerServiceImpl final : public radiosity::v1::WorkerService::CallbackService {
 public:
  WorkerServiceImpl(RenderService* s, const Authorizer* auth) : s_(s), auth_(auth) {}
  grpc::ServerWriteReactor<radiosity::v1::ConnectResponse>* Connect(
      grpc::CallbackServerContext*, const radiosity::v1::ConnectRequest*) override;
  grpc::ServerUnaryReactor* LeaseTasks(grpc::CallbackServerContext*,
                                       const radiosity::v1::LeaseTasksRequest*,
                                       radiosity::v1::LeaseTasksResponse*) override;
  grpc::ServerUnaryReactor* Heartbeat(grpc::CallbackServerContext*,
                                      const radiosity::v1::HeartbeatRequest*,
                                      radiosity::v1::HeartbeatResponse*) override;
  grpc::ServerUnaryReactor* CompleteTasks(grpc::CallbackServerContext*,
                                          const radiosity::v1::CompleteTasksRequest*,
                                          radiosity::v1::CompleteTasksResponse*) override;
  grpc::ServerUnaryReactor* FailTask(grpc::CallbackServerContext*,
                                     const radiosity::v1::FailTaskRequest*,
                                     radiosity::v1::FailTaskResponse*) override;

 private:
  // The worker token, then the session's secret (WorkerRegistry::CheckSession).
  grpc::Status Check(const grpc::CallbackServerContext& ctx, const std::string& worker_id,
                     const std::string& session) const;

  RenderService* s_;
  const Authorizer* auth_;
};

// All services of rad-server on one grpc::Server.
struct ServerEndpoints {
  std::string listen;                       // "unix:PATH" or "HOST:PORT" (port 0: any free port)
  std::string tls_cert_file, tls_key_file;  // both or neither
  // A stream blocked this long on its peer (one Read or Write of an upload, a download, a
  // WatchJob) is cancelled: silent clients cannot hold threads. Seconds, > 0.
  double stream_stall_seconds = 60;
  // Threads the server runs calls on at most (gRPC ResourceQuota); calls beyond them are
  // RESOURCE_EXHAUSTED. >= 8.
  int max_threads = 256;
  int64_t max_client_upload_bytes = 256ll << 30;  // BlobServiceImpl::Options
};

class RpcServer {
 public:
  // Builds and starts the server; `bound` receives the address actually listened on.
  static absl::StatusOr<std::unique_ptr<RpcServer>> Start(RenderService* s,
                                                          const ServerEndpoints& ep,
                                                          std::unique_ptr<Authorizer> auth,
                                                          std::string* bound);
  // Stops accepting calls, ends open streams (workers see their Connect end) within
  // `grace_seconds`.
  void Shutdown(double grace_seconds);
  grpc::Server* server() { return server_.get(); }

 private:
  std::unique_ptr<Authorizer> auth_;
  std::unique_ptr<StreamWatchdog> watchdog_;
  std::unique_ptr<BlobServiceImpl> blobs_;
  std::unique_ptr<JobServiceImpl> jobs_;
  std::unique_ptr<WorkerServiceImpl> workers_;
  std::unique_ptr<grpc::Server> server_;
};

}  // namespace rad
