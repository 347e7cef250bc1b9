// rad-server: queues render jobs and shards their work across rad-baker and rad-tracer
// workers over gRPC (docs/service.md).
//   rad-server --listen ADDR --data DIR [options]
// Exit codes: 0 after SIGTERM/SIGINT (clean shutdown); 1 bad configuration (the message says
// which option); 3 internal error.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <fstream>
#include <thread>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "absl/strings/str_cat.h"
#include "core/util/crash.h"
#include "core/util/logging.h"
#include "rpc/auth.h"
#include "server/grpc_services.h"
#include "server/render_service.h"
#include "server/web/metrics_http.h"
#include "server/web/web_server.h"

namespace {
std::atomic<int> g_signal{0};
void OnSignal(int sig) { g_signal = sig; }
}  // namespace

int main(int argc, char** argv) {
  rad::InstallCrashHandler("rad-server", argc, argv);
  CLI::App app{"rad-server: queues render jobs and shards them across baker and tracer workers"};
  std::string listen, data, client_token_file, worker_token_file, tls_cert, tls_key, ready_file,
      log_format = "text";
  bool insecure = false;
  rad::ServiceOptions o;
  double retention_hours = o.retention_seconds / 3600;
  double grace = 5;
  app.add_option("--listen", listen,
                 "address: unix:PATH, HOST:PORT (port 0 picks a free port; see --ready-file)")
      ->required();
  app.add_option("--data", data, "data directory (jobs.sqlite, blobs/, jobs/); created if missing")
      ->required();
  app.add_option("--client-token-file", client_token_file,
                 "file whose first line is the token clients must send");
  app.add_option("--worker-token-file", worker_token_file,
                 "file whose first line is the token workers must send");
  app.add_flag("--insecure", insecure,
               "allow a non-loopback address without tokens, or with tokens but without TLS");
  app.add_option("--tls-cert", tls_cert, "PEM certificate chain: serve TLS (with --tls-key)");
  app.add_option("--tls-key", tls_key, "PEM private key of --tls-cert");
  app.add_option("--lease-seconds", o.lease_seconds,
                 "seconds a task lease lasts without a heartbeat (default 30)")
      ->check(CLI::Range(1.0, 3600.0));
  app.add_option("--task-deadline-seconds", o.task_deadline_seconds,
                 "a lease ends this long after it began, heartbeats or not (default 1800)")
      ->check(CLI::Range(1.0, 1e7));
  double job_hours = 72;
  app.add_option("--max-job-hours", job_hours,
                 "a job not ended this long after its submit fails; 0: no limit (default 72)")
      ->check(CLI::Range(0.0, 1e5));
  app.add_option("--unserved-job-seconds", o.unserved_job_seconds,
                 "a bake pinned to a GL renderer no connected baker has fails after this "
                 "(default 900)")
      ->check(CLI::Range(1.0, 1e7));
  app.add_option("--max-attempts", o.max_attempts,
                 "leases per task before its job fails (default 3)")
      ->check(CLI::Range(1, 100));
  app.add_option("--retention-hours", retention_hours,
                 "finished jobs and unreferenced blobs are removed after this (default 168)")
      ->check(CLI::Range(0.001, 1e6));
  app.add_option("--max-running-jobs", o.max_running_jobs, "jobs planned at once (default 4)")
      ->check(CLI::Range(1, 1000));
  app.add_option("--max-queued-jobs", o.max_queued_jobs,
                 "queued jobs beyond which Submit is RESOURCE_EXHAUSTED (default 1000)")
      ->check(CLI::Range(1, 1000000));
  app.add_option("--max-upload-bytes", o.max_upload_bytes, "largest blob (default 8 GiB)")
      ->check(CLI::Range(int64_t{1}, int64_t{1} << 50));
  app.add_option("--max-job-input-bytes", o.max_job_input_bytes,
                 "largest sum of a job's files (default 16 GiB)")
      ->check(CLI::Range(int64_t{1}, int64_t{1} << 50));
  double stall_seconds = 60;
  app.add_option("--stream-stall-seconds", stall_seconds,
                 "a stream blocked this long on its peer (upload, download, watch) is cancelled "
                 "(default 60)")
      ->check(CLI::Range(0.1, 1e6));
  int max_threads = 256;
  app.add_option("--max-rpc-threads", max_threads,
                 "threads gRPC calls run on at most; more calls are RESOURCE_EXHAUSTED (default "
                 "256)")
      ->check(CLI::Range(8, 100000));
  double min_free_mb = 1024;
  app.add_option("--min-free-disk-mb", min_free_mb,
                 "uploads and submits that would leave less free on --data are refused "
                 "(RESOURCE_EXHAUSTED; default 1024; 0: none)")
      ->check(CLI::Range(0.0, 1e9));
  double client_upload_gb = 256;
  app.add_option("--max-client-upload-gb", client_upload_gb,
                 "GiB one client (peer address) may upload in 24 h (default 256)")
      ->check(CLI::Range(0.001, 1e9));
  app.add_option("--max-triangles", o.limits.max_triangles,
                 "largest scene accepted, triangles (default 50 M)")
      ->check(CLI::Range(uint64_t{1}, uint64_t{1} << 40));
  uint64_t texture_texels = 64ull << 20;
  app.add_option("--max-texture-texels", texture_texels,
                 "most texels in all of a scene's textures together (12 bytes each once decoded; "
                 "default 64 Mi)")
      ->check(CLI::Range(uint64_t{1}, uint64_t{1} << 34));
  app.add_option("--max-texels", o.max_texels,
                 "most lightmap texels of one job (about 300 bytes of server memory each while "
                 "it bakes; default 8 Mi)")
      ->check(CLI::Range(uint64_t{1}, uint64_t{1} << 34));
  app.add_option("--max-plan-starts", o.max_plan_starts,
                 "a job whose planning the server died in this many times fails (default 4)")
      ->check(CLI::Range(1, 1000));
  app.add_option("--max-concurrent-submits", o.max_concurrent_submits,
                 "submits that load their scene at once; more wait (up to 60 s) (default 2)")
      ->check(CLI::Range(1, 1000));
  app.add_option("--shutdown-grace-seconds", grace,
                 "seconds open calls get to finish at SIGTERM (default 5)")
      ->check(CLI::Range(0.0, 600.0));
  std::string http;
  app.add_option("--http", http,
                 "serve the web UI and its JSON API at HOST:PORT (docs/web.md; default: off)");
  std::string metrics;
  app.add_option("--metrics", metrics,
                 "serve Prometheus metrics over HTTP at HOST:PORT/metrics (default: off)");
  app.add_option("--ready-file", ready_file,
                 "write the address actually listened on to this file once serving");
  app.add_option("--log-format", log_format, "text (key=value) or json")
      ->check(CLI::IsMember({"text", "json"}));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  rad::SetupLogging("rad-server", log_format);
  o.data_dir = data;
  o.limits.max_texture_pixels = std::min(o.limits.max_texture_pixels, texture_texels);
  o.limits.max_scene_texture_pixels = texture_texels;
  o.retention_seconds = retention_hours * 3600;
  o.max_job_seconds = job_hours * 3600;
  o.min_free_disk_bytes = static_cast<int64_t>(min_free_mb * 1048576.0);
  o.max_client_upload_bytes = static_cast<int64_t>(client_upload_gb * 1073741824.0);
  if (tls_cert.empty() != tls_key.empty()) {
    std::fprintf(stderr, "rad-server: --tls-cert and --tls-key go together\n");
    return 1;
  }
  std::string client_token, worker_token;
  for (auto [file, token] : {std::pair{&client_token_file, &client_token},
                             std::pair{&worker_token_file, &worker_token}}) {
    if (file->empty()) continue;
    auto t = rad::ReadTokenFile(*file);
    if (!t.ok()) {
      std::fprintf(stderr, "rad-server: %s\n", std::string(t.status().message()).c_str());
      return 1;
    }
    *token = *t;
  }
  if (!rad::IsLocalAddress(listen) && (client_token.empty() || worker_token.empty()) && !insecure) {
    std::fprintf(stderr,
                 "rad-server: %s is not a loopback address or Unix socket: give "
                 "--client-token-file and --worker-token-file (or --insecure to serve anyone)\n",
                 listen.c_str());
    return 1;
  }
  if (auto st = rad::CheckTokenTransport(listen, !client_token.empty() || !worker_token.empty(),
                                         !tls_cert.empty(), insecure, "--tls-cert/--tls-key");
      !st.ok()) {
    std::fprintf(stderr, "rad-server: %s\n", std::string(st.message()).c_str());
    return 1;
  }
  const bool http_local = http.empty() || rad::IsLocalAddress(http);
  if (!http_local && !insecure && (client_token.empty() || tls_cert.empty())) {
    std::fprintf(stderr,
                 "rad-server: --http %s is not a loopback address: give --client-token-file and "
                 "--tls-cert/--tls-key (the token must not cross the network in plaintext), or "
                 "--insecure\n",
                 http.c_str());
    return 1;
  }
  o.live_lightmaps = !http.empty();
  auto service = rad::RenderService::Create(o);
  if (!service.ok()) {
    std::fprintf(stderr, "rad-server: %s\n", std::string(service.status().message()).c_str());
    return 1;
  }
  std::string bound;
  auto rpc = rad::RpcServer::Start(
      service->get(),
      {listen, tls_cert, tls_key, stall_seconds, max_threads, o.max_client_upload_bytes},
      std::make_unique<rad::Authorizer>(client_token, worker_token), &bound);
  if (!rpc.ok()) {
    std::fprintf(stderr, "rad-server: %s\n", std::string(rpc.status().message()).c_str());
    return 1;
  }
  (*service)->Start();
  std::unique_ptr<rad::MetricsHttpServer> metrics_server;
  if (!metrics.empty()) {
    std::string metrics_bound;
    rad::RenderService* svc = service->get();
    auto m = rad::MetricsHttpServer::Start(
        metrics, [svc] { return svc->MetricsText(); }, &metrics_bound);
    if (!m.ok()) {
      std::fprintf(stderr, "rad-server: %s\n", std::string(m.status().message()).c_str());
      (*rpc)->Shutdown(0);
      return 1;
    }
    metrics_server = *std::move(m);
    spdlog::info("event=metrics address={}", metrics_bound);
  }
  std::unique_ptr<rad::WebServer> web;
  if (!http.empty()) {
    rad::WebOptions wo;
    wo.address = http;
    wo.tls_cert = tls_cert;
    wo.tls_key = tls_key;
    wo.client_token = client_token;
    wo.require_token = !http_local && !client_token.empty();
    std::string http_bound;
    auto w = rad::WebServer::Start(service->get(), wo, &http_bound);
    if (!w.ok()) {
      std::fprintf(stderr, "rad-server: %s\n", std::string(w.status().message()).c_str());
      (*rpc)->Shutdown(0);
      return 1;
    }
    web = *std::move(w);
    spdlog::info("event=http address={} url={}://{}/ tokens={}", http_bound,
                 tls_cert.empty() ? "http" : "https", http_bound, wo.require_token);
  }
  spdlog::info("event=listening address={} data={} tls={} tokens={}", bound, data,
               !tls_cert.empty(), !client_token.empty() || !worker_token.empty());
  if (!ready_file.empty()) {
    const std::string tmp = ready_file + ".tmp";
    std::ofstream(tmp) << bound << "\n";
    std::rename(tmp.c_str(), ready_file.c_str());
  }
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGPIPE, SIG_IGN);
  while (g_signal == 0) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  spdlog::info("event=shutdown signal={}", g_signal.load());
  (*service)->BeginShutdown();  // the sessions the RPC stop ends cost their tasks nothing
  if (web) web->Stop();         // ends the event streams
  (*rpc)->Shutdown(grace);
  metrics_server.reset();
  (*service)->Shutdown();
  return 0;
}
