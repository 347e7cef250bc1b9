// One session of a worker with rad-server (worker.proto): the channel, the Connect stream that
// keeps the session alive, a thread that reads its nudges (tasks became available) and a
// heartbeat thread that renews the worker's leases every lease_seconds / 3. The session ends
// when the stream ends, a heartbeat says the server forgot the worker, or the object is
// destroyed (which cancels the stream and joins both threads). Thread-safe.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <grpcpp/grpcpp.h>

#include "radiosity/v1/blob.grpc.pb.h"
#include "radiosity/v1/worker.grpc.pb.h"
#include "worker/serve/worker_loop.h"

namespace rad {

// The stubs of one channel to the server (also used alone by run-task).
struct ServerStubs {
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<radiosity::v1::WorkerService::Stub> workers;
  std::unique_ptr<radiosity::v1::BlobService::Stub> blobs;
  static ServerStubs Open(const WorkerLoopOptions& o);
};

class WorkerSession {
 public:
  // Opens the Connect stream; on success the session has an id and runs its threads. On
  // failure *error holds the server's answer (UNAUTHENTICATED / INVALID_ARGUMENT: a
  // configuration error; anything else: retry later).
  static std::unique_ptr<WorkerSession> Connect(const WorkerLoopOptions& o,
                                                const std::atomic<bool>* stop, grpc::Status* error);
  ~WorkerSession();
  WorkerSession(const WorkerSession&) = delete;
  WorkerSession& operator=(const WorkerSession&) = delete;

  const std::string& id() const { return id_; }
  const std::string& secret() const { return secret_; }  // ConnectResponse.session
  bool alive() const { return alive_; }
  radiosity::v1::WorkerService::Stub* workers() { return stubs_.workers.get(); }
  radiosity::v1::BlobService::Stub* blobs() { return stubs_.blobs.get(); }

  // Nudges received so far, and a wait until another arrives, `seconds` pass, the session
  // ends or *stop.
  uint64_t nudges() const;
  void WaitForNudge(uint64_t seen, double seconds);

 private:
  WorkerSession(const WorkerLoopOptions& o, const std::atomic<bool>* stop) : o_(o), stop_(stop) {}
  void ReadNudges();
  void Heartbeats();

  const WorkerLoopOptions& o_;
  const std::atomic<bool>* stop_;
  ServerStubs stubs_;
  grpc::ClientContext connect_ctx_;
  std::unique_ptr<grpc::ClientReader<radiosity::v1::ConnectResponse>> reader_;
  std::string id_, secret_;
  double lease_seconds_ = 30;
  std::atomic<bool> alive_{true};
  mutable std::mutex mu_;
  std::condition_variable nudge_cv_;
  uint64_t nudges_ = 0;
  std::thread watcher_, heartbeat_;
};

}  // namespace rad
