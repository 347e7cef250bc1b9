// A minimal HTTP/1.1 endpoint for Prometheus scrapes: `GET /metrics` answers the text that
// `body()` returns (text/plain; version=0.0.4), `GET /healthz` answers "ok", anything else
// 404 (405 for other methods). One connection at a time, `Connection: close`; a request
// must arrive within 5 s. Enough for scrapers and probes, not a general web server.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "absl/status/statusor.h"

namespace rad {

class MetricsHttpServer {
 public:
  // `address` is HOST:PORT (IPv4 or a name that resolves to one; port 0: any free port).
  // `bound` receives the address actually listened on.
  static absl::StatusOr<std::unique_ptr<MetricsHttpServer>> Start(const std::string& address,
                                                                  std::function<std::string()> body,
                                                                  std::string* bound);
  ~MetricsHttpServer();
  MetricsHttpServer(const MetricsHttpServer&) = delete;
  MetricsHttpServer& operator=(const MetricsHttpServer&) = delete;

 private:
  MetricsHttpServer() = default;
  void Serve();
  int fd_ = -1;
  std::function<std::string()> body_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace rad
