// rad-server's web UI and JSON API over HTTP (rad-server --http HOST:PORT; docs/web.md): an
// embedded HTTP server (cpp-httplib, a thread pool) in the server process, serving the pages
// and bundles compiled into the binary (server/web/web_assets.h) and a small JSON + Server-Sent
// Events API over the same RenderService the gRPC services use. No GL, no gRPC.
//
// Pages: /  (jobs and workers), /jobs/ID (one job), /jobs/ID/view (WebGL2 walk-through),
// /login. API (JSON in the protos' JSON mapping with proto field names, as `rad --json`):
//   GET  /api/v1/jobs                      ListJobsResponse
//   GET  /api/v1/jobs/ID                   Job (with outputs, skip decisions, passes)
//   GET  /api/v1/jobs/ID/spec              the JobSpec as submitted
//   GET  /api/v1/jobs/ID/events            text/event-stream: one `data: <Job>` per change
//                                          (the WatchJob feed), then `event: end` once final
//   GET  /api/v1/jobs/ID/files/PATH        an output by name, or live/… (each pass's files)
//   POST /api/v1/jobs/ID/cancel            Job (needs the header X-Rad-Request: 1)
//   GET  /api/v1/workers                   ListWorkersResponse
// Errors: JSON {"error": message, "code": "NOT_FOUND"}, HTTP 400 (bad request), 401 (token
// missing or wrong), 403 (POST without X-Rad-Request), 404 (no such job, file or path),
// 409 (cancel of a finished job), 500, 503 (stopping).
//
// Security: on a loopback address nothing is asked. Elsewhere, when the server has a client
// token, every page and API call needs it: `Authorization: Bearer TOKEN`, or the session cookie
// the login form sets (HttpOnly, SameSite=Strict, Secure under TLS; random, 12 h, in memory).
// HTTPS when tls_cert/tls_key are given. Every response forbids loading anything from other
// origins (Content-Security-Policy).
#pragma once

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "absl/status/statusor.h"

namespace httplib {
class Server;
struct Request;
struct Response;
}  // namespace httplib

namespace rad {

class RenderService;

struct WebOptions {
  std::string address;            // HOST:PORT; port 0 picks a free one
  std::string tls_cert, tls_key;  // PEM files: HTTPS (both or neither)
  std::string client_token;       // empty: no token asked
  bool require_token = false;     // ask for client_token (false on loopback)
  int threads = 32;               // HTTP worker threads (each open event stream holds one)
};

class WebServer {
 public:
  // Listens and serves in a thread of its own; *bound is HOST:PORT actually listened on.
  static absl::StatusOr<std::unique_ptr<WebServer>> Start(RenderService* service,
                                                          const WebOptions& options,
                                                          std::string* bound);
  ~WebServer();  // Stop()
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;
  // Ends the event streams and stops listening.
  void Stop();

 private:
  WebServer(RenderService* service, WebOptions options);
  void Routes();
  void ApiRoutes();
  // Whether the request carries the client token (header or session cookie); always true
  // when no token is asked.
  bool Authorized(const httplib::Request& req);
  std::string NewSession();

  RenderService* service_;
  WebOptions options_;
  std::unique_ptr<httplib::Server> http_;
  std::thread thread_;
  std::atomic<bool> stopping_{false};
  std::mutex mu_;
  std::map<std::string, double> sessions_;  // session id -> expiry (steady seconds)
};

}  // namespace rad
