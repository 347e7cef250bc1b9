// The `serve` and `run-task` subcommands shared by rad-baker and rad-tracer: the same options
// (docs/cli.md), the same SIGTERM handling, the same exit codes.
//   <program> serve --server ADDR [--token-file F] [--tls-ca F] [--tls-name N]
//                   [--cache-dir DIR] [--cache-bytes N] [--health-listen ADDR]
//   <program> run-task --server ADDR --task FILE [...same connection options]
#pragma once

#include <functional>
#include <string>

#include <CLI/CLI.hpp>

#include "worker/serve/worker_loop.h"

namespace rad {

struct ServeCommand {
  WorkerLoopOptions options;
  std::string token_file, task_file, log_format = "text";
  bool insecure = false;  // --insecure: a token to a non-loopback server without TLS
  CLI::App* serve = nullptr;
  CLI::App* run_task = nullptr;
};

// Adds both subcommands to `app`.
void AddServeCommands(CLI::App* app, ServeCommand* cmd);

// After parsing: reads the token, fills defaults (cache directory, hostname, CPU), sets the
// log format, installs SIGTERM/SIGINT handling and runs serve or run-task with the handler
// that `make_handler` builds (after the worker's device is up). Returns the exit code.
int RunServeCommand(ServeCommand* cmd,
                    const std::function<absl::StatusOr<std::unique_ptr<TaskHandler>>(
                        radiosity::v1::ConnectRequest* caps)>& make_handler);

}  // namespace rad
