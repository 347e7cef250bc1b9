#include "server/metrics_http.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstring>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace rad {
namespace {

void SendAll(int fd, const std::string& s) {
  size_t off = 0;
  while (off < s.size()) {
    const ssize_t n = send(fd, s.data() + off, s.size() - off, MSG_NOSIGNAL);
    if (n <= 0) return;
    off += static_cast<size_t>(n);
  }
}

std::string Response(int code, const char* reason, const std::string& type,
                     const std::string& body) {
  return absl::StrCat("HTTP/1.1 ", code, " ", reason, "\r\nContent-Type: ", type,
                      "\r\nContent-Length: ", body.size(), "\r\nConnection: close\r\n\r\n", body);
}

}  // namespace

absl::StatusOr<std::unique_ptr<MetricsHttpServer>> MetricsHttpServer::Start(
    const std::string& address, std::function<std::string()> body, std::string* bound) {
  const size_t colon = address.rfind(':');
  if (colon == std::string::npos)
    return absl::InvalidArgumentError(absl::StrCat("--metrics ", address, ": expected HOST:PORT"));
  const std::string host = address.substr(0, colon), port = address.substr(colon + 1);
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE;
  addrinfo* res = nullptr;
  if (getaddrinfo(host.empty() ? nullptr : host.c_str(), port.c_str(), &hints, &res) != 0 || !res)
    return absl::InvalidArgumentError(absl::StrCat("--metrics ", address, ": cannot resolve"));
  std::unique_ptr<MetricsHttpServer> s(new MetricsHttpServer());
  s->body_ = std::move(body);
  s->fd_ = socket(res->ai_family, res->ai_socktype | SOCK_CLOEXEC, 0);
  const int one = 1;
  setsockopt(s->fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  const bool ok =
      s->fd_ >= 0 && bind(s->fd_, res->ai_addr, res->ai_addrlen) == 0 && listen(s->fd_, 16) == 0;
  freeaddrinfo(res);
  if (!ok)
    return absl::UnavailableError(
        absl::StrCat("--metrics ", address, ": cannot listen: ", std::strerror(errno)));
  sockaddr_in sa{};
  socklen_t len = sizeof(sa);
  getsockname(s->fd_, reinterpret_cast<sockaddr*>(&sa), &len);
  char ip[INET_ADDRSTRLEN] = {0};
  inet_ntop(AF_INET, &sa.sin_addr, ip, sizeof(ip));
  *bound = absl::StrCat(ip, ":", ntohs(sa.sin_port));
  s->thread_ = std::thread([p = s.get()] { p->Serve(); });
  return s;
}

MetricsHttpServer::~MetricsHttpServer() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (fd_ >= 0) close(fd_);
}

void MetricsHttpServer::Serve() {
  while (!stop_) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, 200) <= 0) continue;
    const int c = accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (c < 0) continue;
    std::string req;
    char buf[2048];
    for (int waited = 0;
         waited < 5000 && !absl::StrContains(req, "\r\n\r\n") && req.size() < 16384;) {
      pollfd q{c, POLLIN, 0};
      if (poll(&q, 1, 100) <= 0) {
        waited += 100;
        continue;
      }
      const ssize_t n = recv(c, buf, sizeof(buf), 0);
      if (n <= 0) break;
      req.append(buf, static_cast<size_t>(n));
    }
    const std::string line = req.substr(0, req.find("\r\n"));
    if (absl::StartsWith(line, "GET /metrics ") || absl::StartsWith(line, "GET /metrics?"))
      SendAll(c, Response(200, "OK", "text/plain; version=0.0.4; charset=utf-8", body_()));
    else if (absl::StartsWith(line, "GET /healthz "))
      SendAll(c, Response(200, "OK", "text/plain", "ok\n"));
    else if (absl::StartsWith(line, "GET "))
      SendAll(c, Response(404, "Not Found", "text/plain", "not found: try /metrics\n"));
    else
      SendAll(c, Response(405, "Method Not Allowed", "text/plain", "GET only\n"));
    close(c);
  }
}

}  // namespace rad
