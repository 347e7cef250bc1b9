// The Prometheus endpoint (rad-server --metrics HOST:PORT): `GET /metrics` answers the text
// that `body()` returns (text/plain; version=0.0.4), `GET /healthz` answers "ok", anything
// else 404. cpp-httplib with a pool of 4 threads and 5 s read/write timeouts, so a client that
// connects and sends nothing (or reads slowly) holds one thread for at most 5 s, never the
// probes and scrapes of everyone else.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "absl/status/statusor.h"

namespace httplib {
class Server;
}

namespace rad {

class MetricsHttpServer {
 public:
  // `address` is HOST:PORT (port 0: any free port). `bound` receives the address actually
  // listened on.
  static absl::StatusOr<std::unique_ptr<MetricsHttpServer>> Start(const std::string& address,
                                                                  std::function<std::string()> body,
                                                                  std::string* bound);
  ~MetricsHttpServer();
  MetricsHttpServer(const MetricsHttpServer&) = delete;
  MetricsHttpServer& operator=(const MetricsHttpServer&) = delete;

 private:
  MetricsHttpServer() = default;
  std::unique_ptr<httplib::Server> http_;
  std::thread thread_;
};

// Binds `server` to "HOST:PORT" or "[V6]:PORT" (port 0: any free one) and returns the address
// bound ("[::1]:8080" for IPv6). Errors name `flag` ("--http", "--metrics").
absl::StatusOr<std::string> BindHttp(httplib::Server* server, const std::string& flag,
                                     const std::string& address);

}  // namespace rad
