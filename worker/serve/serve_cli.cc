#include "worker/serve/serve_cli.h"

#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdlib>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "core/util/exit_codes.h"
#include "core/util/sysinfo.h"
#include "rpc/auth.h"

namespace rad {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

void AddConnection(CLI::App* c, ServeCommand* cmd) {
  WorkerLoopOptions& o = cmd->options;
  c->add_option("--server", o.server, "rad-server address: unix:PATH or HOST:PORT")
      ->envname("RAD_SERVER")
      ->required();
  c->add_option("--token-file", cmd->token_file,
                "file whose first line is the worker token (servers with tokens)")
      ->envname("RAD_WORKER_TOKEN_FILE");
  c->add_option("--tls-ca", o.ca_file, "PEM CA certificate: connect with TLS, verify the server");
  c->add_option("--tls-name", o.tls_name, "server name to verify (default: from --server)");
  c->add_flag("--insecure", cmd->insecure,
              "send the token to a non-loopback server without TLS (it can be read on the way)");
  c->add_option("--cache-dir", o.cache_dir,
                "blob cache and work directory, one process per directory (default: "
                "$XDG_CACHE_HOME or /tmp, /PROGRAM-UID-PID)");
  c->add_option("--cache-bytes", o.cache_bytes, "blob cache budget in bytes (default 4 GiB)")
      ->check(CLI::Range(int64_t{1} << 20, int64_t{1} << 50));
  c->add_option("--log-format", cmd->log_format, "text (key=value) or json")
      ->check(CLI::IsMember({"text", "json"}));
}

}  // namespace

void AddServeCommands(CLI::App* app, ServeCommand* cmd) {
  cmd->serve = app->add_subcommand(
      "serve", "work for rad-server: lease tasks, compute them, report (until SIGTERM)");
  AddConnection(cmd->serve, cmd);
  cmd->serve->add_option("--health-listen", cmd->options.health_listen,
                         "serve the gRPC health service here (HOST:PORT) for container probes");
  cmd->serve
      ->add_option("--parallel", cmd->options.parallel,
                   "tasks leased and computed at once (tracer default: all cores; baker: 1)")
      ->check(CLI::Range(1, 256));
  cmd->serve
      ->add_option("--drain-seconds", cmd->options.drain_seconds,
                   "after SIGTERM: seconds the tasks in hand may run to completion before "
                   "they are handed back and the worker exits (default 30; 0: hand back at once)")
      ->check(CLI::Range(0.0, 86400.0));
  cmd->run_task = app->add_subcommand(
      "run-task", "run one saved task alone (the reproduce line a failed task prints)");
  AddConnection(cmd->run_task, cmd);
  cmd->run_task->add_option("--task", cmd->task_file, "task file (radiosity.v1.Task)")->required();
}

int RunServeCommand(ServeCommand* cmd,
                    const std::function<absl::StatusOr<std::unique_ptr<TaskHandler>>(
                        radiosity::v1::ConnectRequest* caps)>& make_handler) {
  WorkerLoopOptions& o = cmd->options;
  if (!cmd->token_file.empty()) {
    auto t = ReadTokenFile(cmd->token_file);
    if (!t.ok()) {
      spdlog::error("{}", std::string(t.status().message()));
      return 1;
    }
    o.token = *t;
  }
  if (!o.ca_file.empty()) {
    auto pem = ReadCaFile(o.ca_file);
    if (!pem.ok()) {
      spdlog::error("{}", std::string(pem.status().message()));
      return 1;
    }
    o.ca_pem = *pem;
  }
  if (auto st = CheckTokenTransport(o.server, !o.token.empty(), !o.ca_pem.empty(), cmd->insecure,
                                    "--tls-ca");
      !st.ok()) {
    spdlog::error("{}", std::string(st.message()));
    return 1;
  }
  if (o.cache_dir.empty()) {
    const char* xdg = std::getenv("XDG_CACHE_HOME");
    o.cache_dir =
        absl::StrCat(xdg && *xdg ? xdg : "/tmp", "/", o.program, "-", getuid(), "-", getpid());
  }
  char host[256] = {0};
  gethostname(host, sizeof(host) - 1);
  o.caps.set_hostname(host);
  o.caps.set_cpu(CpuModel());
  o.caps.set_version(BuildVersion());
  auto handler = make_handler(&o.caps);
  if (!handler.ok()) {
    spdlog::error("{}", std::string(handler.status().message()));
    return ExitCodeFor(handler.status()) == 1 ? 1 : 3;
  }
  absl::Status st;
  if (cmd->run_task->parsed()) {
    st = RunSavedTask(o, cmd->task_file, handler->get());
  } else {
    std::signal(SIGTERM, OnSignal);
    std::signal(SIGINT, OnSignal);
    std::signal(SIGPIPE, SIG_IGN);
    st = RunWorkerLoop(o, handler->get(), &g_stop);
  }
  if (!st.ok()) {
    spdlog::error("{}", std::string(st.message()));
    return ExitCodeFor(st);
  }
  return 0;
}

}  // namespace rad
