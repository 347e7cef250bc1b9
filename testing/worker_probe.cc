// rad-test-worker: a worker that misbehaves on purpose, for the hardening tests
// (tests/hardening_test.sh). It speaks WorkerService directly (no rad-baker code) and does
// what a broken or hostile worker would: connect as another build, use a wrong session
// secret, ask for more tasks than allowed, or lease tasks and keep heartbeating without ever
// finishing them (a hung GL call). It prints one line per step, "step key=value ...", and
// exits 0 unless it could not reach the server.
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include <grpcpp/grpcpp.h>
#include <CLI/CLI.hpp>

#include "radiosity/v1/worker.grpc.pb.h"
#include "rpc/auth.h"

namespace pb = radiosity::v1;

namespace {

void Print(const char* step, const grpc::Status& st, const std::string& more = "") {
  std::printf("%s code=%d ok=%d%s msg=\"%s\"\n", step, static_cast<int>(st.error_code()), st.ok(),
              more.c_str(), st.error_message().c_str());
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"rad-test-worker: a misbehaving worker for the hardening tests"};
  std::string server, token_file, kind = "baker", renderer = "probe renderer";
  std::string version = rad::BuildVersion(), session;
  int max_tasks = 1;
  double hold = 0, heartbeat_every = 1;
  app.add_option("--server", server, "rad-server address")->required();
  app.add_option("--worker-token-file", token_file, "worker token (first line)");
  app.add_option("--kind", kind, "baker or tracer")->check(CLI::IsMember({"baker", "tracer"}));
  app.add_option("--renderer", renderer, "GL renderer string to claim (bakers)");
  app.add_option("--version", version, "build version to claim (default: this build's)");
  app.add_option("--session", session, "session secret to use instead of the server's");
  app.add_option("--max-tasks", max_tasks, "max_tasks of the lease call (0: do not lease)");
  app.add_option("--hold", hold, "seconds to heartbeat and hold the leased tasks, never done");
  app.add_option("--heartbeat-seconds", heartbeat_every, "heartbeat period while holding");
  CLI11_PARSE(app, argc, argv);

  std::string token;
  if (!token_file.empty()) {
    auto t = rad::ReadTokenFile(token_file);
    if (!t.ok()) {
      std::fprintf(stderr, "%s\n", std::string(t.status().message()).c_str());
      return 2;
    }
    token = *t;
  }
  auto channel = rad::MakeChannel(server, token);
  auto stub = pb::WorkerService::NewStub(channel);
  pb::ConnectRequest req;
  req.set_kind(kind == "baker" ? pb::WORKER_KIND_BAKER : pb::WORKER_KIND_TRACER);
  if (kind == "baker") req.set_gl_renderer(renderer);
  req.set_threads(1);
  req.set_hostname("probe");
  req.set_version(version);
  grpc::ClientContext connect_ctx;
  auto stream = stub->Connect(&connect_ctx, req);
  pb::ConnectResponse first;
  if (!stream->Read(&first)) {
    Print("connect", stream->Finish());
    return 0;
  }
  Print("connect", grpc::Status::OK, " worker=" + first.worker_id());
  if (session.empty()) session = first.session();
  if (max_tasks > 0) {
    grpc::ClientContext ctx;
    pb::LeaseTasksRequest lr;
    lr.set_worker_id(first.worker_id());
    lr.set_session(session);
    lr.set_max_tasks(max_tasks);
    pb::LeaseTasksResponse leased;
    for (int i = 0; i < 100; ++i) {  // the planner adds tasks asynchronously: up to ~10 s
      grpc::ClientContext c;
      leased.Clear();
      const grpc::Status st = stub->LeaseTasks(&c, lr, &leased);
      if (!st.ok() || leased.tasks_size() > 0) {
        Print("lease", st, " tasks=" + std::to_string(leased.tasks_size()));
        if (!st.ok()) hold = 0;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      if (i == 99) Print("lease", st, " tasks=0");
    }
  }
  const auto until = std::chrono::steady_clock::now() +
                     std::chrono::milliseconds(static_cast<int64_t>(hold * 1000));
  while (std::chrono::steady_clock::now() < until) {
    grpc::ClientContext ctx;
    pb::HeartbeatRequest hr;
    hr.set_worker_id(first.worker_id());
    hr.set_session(session);
    pb::HeartbeatResponse resp;
    const grpc::Status st = stub->Heartbeat(&ctx, hr, &resp);
    Print("heartbeat", st, " leased=" + std::to_string(resp.leased_tasks()));
    std::this_thread::sleep_for(
        std::chrono::milliseconds(static_cast<int64_t>(heartbeat_every * 1000)));
  }
  connect_ctx.TryCancel();
  (void)stream->Finish();
  return 0;
}
