// The HTTP server, its security (tokens, sessions, headers) and the pages; the API is in
// web_api.cc.
#include "server/web/web_server.h"

#include <httplib.h>

#include <chrono>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "rpc/auth.h"
#include "server/web/metrics_http.h"
#include "server/web/web_assets.h"

namespace rad {
namespace {

constexpr char kSessionCookie[] = "rad_session";
constexpr double kSessionSeconds = 12 * 3600;

double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void SendAsset(const char* name, httplib::Response& res) {
  const WebAsset* a = FindWebAsset(name);
  if (!a) {
    res.status = 404;
    res.set_content("not found\n", "text/plain");
    return;
  }
  res.set_content(reinterpret_cast<const char*>(a->data), a->size, a->content_type);
  res.set_header("Cache-Control", "no-cache");
}

// A same-site path to return to after the login: "/..." but not "//..." (another host), only
// URL-safe characters; "/" otherwise.
std::string SafeNext(const std::string& next) {
  if (next.size() < 1 || next.size() > 512 || next[0] != '/' || absl::StartsWith(next, "//"))
    return "/";
  for (char c : next)
    if (!(absl::ascii_isalnum(static_cast<unsigned char>(c)) || c == '/' || c == '-' || c == '_' ||
          c == '.' || c == '~' || c == '%'))
      return "/";
  return next;
}

std::string LoginPage(const std::string& next, const std::string& message) {
  const WebAsset* a = FindWebAsset("login.html");
  std::string page(reinterpret_cast<const char*>(a->data), a->size);
  // `next` passed SafeNext (no quotes or angle brackets); the message is ours.
  return absl::StrReplaceAll(page, {{"<!--NEXT-->", SafeNext(next)}, {"<!--MESSAGE-->", message}});
}

std::string CookieValue(const httplib::Request& req, const std::string& name) {
  const std::string cookies = req.get_header_value("Cookie");
  for (absl::string_view part : absl::StrSplit(cookies, ';')) {
    part = absl::StripAsciiWhitespace(part);
    if (absl::ConsumePrefix(&part, name) && absl::ConsumePrefix(&part, "="))
      return std::string(part);
  }
  return "";
}

}  // namespace

WebServer::WebServer(RenderService* service, WebOptions options)
    : service_(service), options_(std::move(options)) {}

WebServer::~WebServer() { Stop(); }

void WebServer::Stop() {
  stopping_ = true;
  if (http_) http_->stop();
  if (thread_.joinable()) thread_.join();
}

absl::StatusOr<std::unique_ptr<WebServer>> WebServer::Start(RenderService* service,
                                                            const WebOptions& options,
                                                            std::string* bound) {
  if (options.tls_cert.empty() != options.tls_key.empty())
    return absl::InvalidArgumentError("--http: TLS needs both a certificate and a key");
  std::unique_ptr<WebServer> w(new WebServer(service, options));
  if (!options.tls_cert.empty()) {
    auto ssl =
        std::make_unique<httplib::SSLServer>(options.tls_cert.c_str(), options.tls_key.c_str());
    if (!ssl->is_valid())
      return absl::InvalidArgumentError(
          absl::StrCat("--http: cannot use --tls-cert ", options.tls_cert, " / --tls-key ",
                       options.tls_key, " (unreadable or not a matching PEM pair)"));
    w->http_ = std::move(ssl);
  } else {
    w->http_ = std::make_unique<httplib::Server>();
  }
  const int threads = std::max(2, options.threads);
  w->http_->new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  w->http_->set_read_timeout(30, 0);
  w->http_->set_write_timeout(30, 0);
  w->http_->set_payload_max_length(64 * 1024);  // requests carry no more than a login form
  w->Routes();
  w->ApiRoutes();
  auto b = BindHttp(w->http_.get(), "--http", options.address);
  if (!b.ok()) return b.status();
  *bound = *b;
  WebServer* raw = w.get();
  w->thread_ = std::thread([raw] { raw->http_->listen_after_bind(); });
  return w;
}

std::string WebServer::NewSession() {
  std::string id = RandomHex(32);
  if (id.empty()) return "";
  std::lock_guard<std::mutex> lock(mu_);
  const double now = SteadySeconds();
  for (auto it = sessions_.begin(); it != sessions_.end();)
    it = it->second < now ? sessions_.erase(it) : std::next(it);
  sessions_[id] = now + kSessionSeconds;
  return id;
}

bool WebServer::Authorized(const httplib::Request& req) {
  if (!options_.require_token) return true;
  std::string auth = req.get_header_value("Authorization");
  if (absl::StartsWith(auth, "Bearer ") && ConstantTimeEqual(auth.substr(7), options_.client_token))
    return true;
  const std::string session = CookieValue(req, kSessionCookie);
  if (session.empty()) return false;
  std::lock_guard<std::mutex> lock(mu_);
  auto it = sessions_.find(session);
  return it != sessions_.end() && it->second >= SteadySeconds();
}

void WebServer::Routes() {
  const bool tls = !options_.tls_cert.empty();
  // Every response: nothing from other origins, no framing, no sniffing. Then the token.
  http_->set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    res.set_header("Content-Security-Policy",
                   "default-src 'self'; img-src 'self' data: blob:; style-src 'self' "
                   "'unsafe-inline'; connect-src 'self'; frame-ancestors 'none'; "
                   "form-action 'self'; base-uri 'none'");
    res.set_header("X-Content-Type-Options", "nosniff");
    res.set_header("Referrer-Policy", "no-referrer");
    if (stopping_) {
      res.status = 503;
      res.set_content("{\"error\": \"server stopping\", \"code\": \"UNAVAILABLE\"}\n",
                      "application/json");
      return httplib::Server::HandlerResponse::Handled;
    }
    const bool api = absl::StartsWith(req.path, "/api/");
    if (api && req.method == "POST" && req.get_header_value("X-Rad-Request") != "1") {
      res.status = 403;
      res.set_content(
          "{\"error\": \"POST needs the header X-Rad-Request: 1\", \"code\": "
          "\"PERMISSION_DENIED\"}\n",
          "application/json");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.path == "/login" || absl::StartsWith(req.path, "/assets/") || Authorized(req))
      return httplib::Server::HandlerResponse::Unhandled;
    if (api) {
      res.status = 401;
      res.set_header("WWW-Authenticate", "Bearer");
      res.set_content(
          "{\"error\": \"this server needs its client token: Authorization: Bearer TOKEN\", "
          "\"code\": \"UNAUTHENTICATED\"}\n",
          "application/json");
    } else {
      res.status = 303;
      res.set_header("Location", absl::StrCat("/login?next=", SafeNext(req.path)));
    }
    return httplib::Server::HandlerResponse::Handled;
  });

  http_->Get("/",
             [](const httplib::Request&, httplib::Response& res) { SendAsset("index.html", res); });
  http_->Get(R"(/jobs/([A-Za-z0-9._-]+))",
             [](const httplib::Request&, httplib::Response& res) { SendAsset("job.html", res); });
  http_->Get(R"(/jobs/([A-Za-z0-9._-]+)/view)",
             [](const httplib::Request&, httplib::Response& res) { SendAsset("view.html", res); });
  http_->Get(R"(/assets/([A-Za-z0-9._-]+))",
             [](const httplib::Request& req, httplib::Response& res) {
               SendAsset(req.matches[1].str().c_str(), res);
             });
  http_->Get("/login", [this](const httplib::Request& req, httplib::Response& res) {
    if (!options_.require_token) {
      res.status = 303;
      res.set_header("Location", SafeNext(req.get_param_value("next")));
      return;
    }
    res.set_content(LoginPage(req.get_param_value("next"), ""), "text/html; charset=utf-8");
  });
  http_->Post("/login", [this, tls](const httplib::Request& req, httplib::Response& res) {
    const std::string next = SafeNext(req.get_param_value("next"));
    if (options_.require_token &&
        !ConstantTimeEqual(req.get_param_value("token"), options_.client_token)) {
      spdlog::warn("event=http_login_refused remote={}", req.remote_addr);
      res.status = 401;
      res.set_content(LoginPage(next, "Wrong token."), "text/html; charset=utf-8");
      return;
    }
    if (options_.require_token) {
      const std::string session = NewSession();
      if (session.empty()) {
        res.status = 500;
        res.set_content("no random bytes for a session\n", "text/plain");
        return;
      }
      res.set_header("Set-Cookie",
                     absl::StrCat(kSessionCookie, "=", session,
                                  "; Path=/; HttpOnly; SameSite=Strict; Max-Age=",
                                  static_cast<int>(kSessionSeconds), tls ? "; Secure" : ""));
    }
    res.status = 303;
    res.set_header("Location", next);
  });
  http_->set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;
    std::string message = absl::StrCat("HTTP ", res.status);
    if (res.status == 400 && req.method == "POST" && !req.has_header("Content-Length"))
      message = "a POST needs a body or Content-Length: 0 (curl -d '')";
    else if (res.status == 404)
      message = absl::StrCat(req.path, ": no such page or API path (docs/web.md)");
    res.set_content(nlohmann::json{{"error", message}}.dump() + "\n", "application/json");
  });
}

}  // namespace rad
