// The serve mode shared by rad-baker and rad-tracer: connect to rad-server, lease tasks, run
// them through a TaskHandler, report results; reconnect with backoff when the server goes
// away; on stop (SIGTERM) finish the tasks being computed and report them, then return; tasks
// still running `drain_seconds` after the stop are handed back (the server re-queues them
// without using an attempt) and the process exits 0 at once. Container stop grace periods
// should be drain_seconds plus a margin (deploy/README.md). The protocol is
// proto/radiosity/v1/worker.proto. This module knows gRPC but not GL: the handlers
// (worker/bake/bake_task.h, worker/trace/trace_task.h) know the work.
#pragma once

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "cas/blob_store.h"
#include "radiosity/v1/worker.pb.h"

namespace rad {

// Returns the local path of a blob (downloaded into the worker's cache when missing).
using BlobFetcher = std::function<absl::StatusOr<std::string>(const BlobDigest&)>;

class TaskHandler {
 public:
  virtual ~TaskHandler() = default;
  // Computes one task; returns the serialized result message of its kind. Must be a pure
  // function of the task and the blobs it names. May be called from several threads when
  // the loop runs tasks in parallel (WorkerLoopOptions::parallel > 1).
  virtual absl::StatusOr<std::string> Run(const radiosity::v1::Task& task,
                                          const BlobFetcher& fetch) = 0;
};

struct WorkerLoopOptions {
  std::string program;            // "rad-baker" / "rad-tracer" (logs, reproduce lines)
  std::string server;             // "unix:PATH" or "HOST:PORT"
  std::string token;              // worker token (empty: none)
  std::string ca_file, tls_name;  // TLS to the server when ca_file is set
  std::string ca_pem;             // ca_file's certificates (RunServeCommand reads them)
  radiosity::v1::ConnectRequest caps;
  std::string cache_dir;            // blob cache (and the task files for reproduce lines)
  int64_t cache_bytes = 4ll << 30;  // evicted down to this after each task
  int parallel = 1;                 // tasks leased and run at once, >= 1
  std::string health_listen;        // optional: gRPC health service for container probes
  double max_backoff_seconds = 10;  // reconnect delay grows to this
  double drain_seconds = 30;        // after stop: how long tasks in hand may run before hand-back
};

// Runs until *stop becomes true. Returns OK after a clean stop; an error only for a bad
// configuration (cache directory unusable, health address taken). When the tasks in hand
// outlive options.drain_seconds after the stop, hands them back and calls std::_Exit(0)
// (they cannot be interrupted: a GL gather runs to its end).
absl::Status RunWorkerLoop(const WorkerLoopOptions& options, TaskHandler* handler,
                           std::atomic<bool>* stop);

// Lays out a job's files (names validated by ValidateSceneFileName) under `dir`, as hard
// links to (or copies of) the cached blobs. Skips files already there.
absl::Status MaterializeFiles(
    const google::protobuf::RepeatedPtrField<radiosity::v1::SceneFile>& files,
    const BlobFetcher& fetch, const std::string& dir);

// Results go to the server in CompleteTasks calls of at most max_bytes serialized bytes
// (the server takes messages of up to 64 MiB; a trace tile's result is at most 1024² pixels,
// 16 MiB) and max_outcomes outcomes, in order; an outcome over max_bytes goes alone.
constexpr size_t kMaxCompletionBytes = 32u << 20;
constexpr int kMaxCompletionOutcomes = 256;
std::vector<radiosity::v1::CompleteTasksRequest> PackCompletions(
    std::vector<radiosity::v1::TaskOutcome> outcomes, const std::string& worker_id,
    const std::string& session, size_t max_bytes = kMaxCompletionBytes,
    int max_outcomes = kMaxCompletionOutcomes);

// `<program> run-task --server ADDR --task FILE`: runs one saved task alone (fetching its
// blobs), prints a summary of the result. For reproducing a failure.
absl::Status RunSavedTask(const WorkerLoopOptions& options, const std::string& task_file,
                          TaskHandler* handler);

}  // namespace rad
