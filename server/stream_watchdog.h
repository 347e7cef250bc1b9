// Ends gRPC streams whose peer stalls: a call marks each Read or Write on a stream with a
// Wait; one that waits longer than the limit (a client that opened an upload and sends
// nothing, a watcher that stopped reading) is cancelled, so a few silent clients cannot hold
// the server's threads. Waiting for the job itself (a WatchJob between changes) is not
// counted: only time blocked on the peer. Thread-safe; one checker thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <thread>

#include <grpcpp/grpcpp.h>

namespace rad {

class StreamWatchdog {
 public:
  explicit StreamWatchdog(double limit_seconds);
  ~StreamWatchdog();
  StreamWatchdog(const StreamWatchdog&) = delete;
  StreamWatchdog& operator=(const StreamWatchdog&) = delete;

  // The call waits on its peer from construction to destruction.
  class Wait {
   public:
    Wait(StreamWatchdog* w, grpc::ServerContextBase* ctx);
    ~Wait();
    Wait(const Wait&) = delete;
    Wait& operator=(const Wait&) = delete;

   private:
    StreamWatchdog* w_;
    uint64_t id_;
  };
  // Streams cancelled so far.
  int64_t cancelled() const { return cancelled_; }

 private:
  void Check();

  const double limit_seconds_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  uint64_t next_ = 0;
  struct Entry {
    grpc::ServerContextBase* ctx;
    std::chrono::steady_clock::time_point since;
    bool cancelled = false;
  };
  std::map<uint64_t, Entry> waits_;
  std::atomic<int64_t> cancelled_{0};
  std::thread thread_;
};

// Runs f (one Read or Write on ctx's stream) under a Wait of `w`; without a watchdog, just f.
template <typename F>
bool Timed(StreamWatchdog* w, grpc::ServerContextBase* ctx, F&& f) {
  if (!w) return f();
  StreamWatchdog::Wait wait(w, ctx);
  return f();
}

}  // namespace rad
