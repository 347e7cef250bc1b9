#include "server/web/metrics_http.h"

#include <httplib.h>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace rad {

absl::StatusOr<std::string> BindHttp(httplib::Server* server, const std::string& flag,
                                     const std::string& address) {
  const size_t colon = address.rfind(':');
  int port = -1;
  if (colon == std::string::npos || !absl::SimpleAtoi(address.substr(colon + 1), &port) ||
      port < 0 || port > 65535)
    return absl::InvalidArgumentError(
        absl::StrCat(flag, " ", address, ": expected HOST:PORT (port 0..65535)"));
  std::string host = address.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  const int got =
      port == 0 ? server->bind_to_any_port(host) : (server->bind_to_port(host, port) ? port : -1);
  if (got <= 0)
    return absl::UnavailableError(
        absl::StrCat(flag, " ", address, ": cannot listen (in use, or no such address)"));
  return absl::StrCat(host.find(':') != std::string::npos ? absl::StrCat("[", host, "]") : host,
                      ":", got);
}

absl::StatusOr<std::unique_ptr<MetricsHttpServer>> MetricsHttpServer::Start(
    const std::string& address, std::function<std::string()> body, std::string* bound) {
  std::unique_ptr<MetricsHttpServer> s(new MetricsHttpServer());
  s->http_ = std::make_unique<httplib::Server>();
  s->http_->new_task_queue = [] { return new httplib::ThreadPool(4); };
  s->http_->set_read_timeout(5, 0);
  s->http_->set_write_timeout(5, 0);
  s->http_->set_keep_alive_timeout(5);
  s->http_->set_payload_max_length(16 * 1024);
  s->http_->Get("/metrics", [body](const httplib::Request&, httplib::Response& res) {
    res.set_content(body(), "text/plain; version=0.0.4; charset=utf-8");
  });
  s->http_->Get("/healthz", [](const httplib::Request&, httplib::Response& res) {
    res.set_content("ok\n", "text/plain");
  });
  s->http_->set_error_handler([](const httplib::Request&, httplib::Response& res) {
    if (res.status == 404) res.set_content("not found: try /metrics\n", "text/plain");
  });
  auto b = BindHttp(s->http_.get(), "--metrics", address);
  if (!b.ok()) return b.status();
  *bound = *b;
  s->thread_ = std::thread([p = s.get()] { p->http_->listen_after_bind(); });
  return s;
}

MetricsHttpServer::~MetricsHttpServer() {
  if (http_) http_->stop();
  if (thread_.joinable()) thread_.join();
}

}  // namespace rad
