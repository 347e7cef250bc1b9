#include "server/stream_watchdog.h"

#include <spdlog/spdlog.h>

namespace rad {

StreamWatchdog::StreamWatchdog(double limit_seconds) : limit_seconds_(limit_seconds) {
  thread_ = std::thread([this] { Check(); });
}

StreamWatchdog::~StreamWatchdog() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

StreamWatchdog::Wait::Wait(StreamWatchdog* w, grpc::ServerContextBase* ctx) : w_(w) {
  std::lock_guard<std::mutex> lock(w_->mu_);
  id_ = ++w_->next_;
  w_->waits_[id_] = {ctx, std::chrono::steady_clock::now()};
}

StreamWatchdog::Wait::~Wait() {
  std::lock_guard<std::mutex> lock(w_->mu_);
  w_->waits_.erase(id_);
}

void StreamWatchdog::Check() {
  const auto limit = std::chrono::duration<double>(limit_seconds_);
  std::unique_lock<std::mutex> lock(mu_);
  while (!stop_) {
    cv_.wait_for(lock, std::chrono::milliseconds(250));
    const auto now = std::chrono::steady_clock::now();
    for (auto& [id, e] : waits_) {
      if (e.cancelled || now - e.since < limit) continue;
      // TryCancel only asks: the blocked Read/Write returns false and the call ends.
      e.ctx->TryCancel();
      e.cancelled = true;
      ++cancelled_;
      spdlog::warn("event=stream_stalled peer={} seconds={:.1f} action=cancelled", e.ctx->peer(),
                   std::chrono::duration<double>(now - e.since).count());
    }
  }
}

}  // namespace rad
