#include "bench/dispatch_bench.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>

#include "core/util/sysinfo.h"
#include "radiosity/v1/worker.grpc.pb.h"
#include "rpc/auth.h"
#include "server/grpc_services.h"
#include "server/render_service.h"
#include "testing/noop_jobs.h"

namespace rad {
namespace fs = std::filesystem;
namespace pb = radiosity::v1;

namespace {

int64_t RssBytes() {
  std::ifstream f("/proc/self/status");
  std::string k;
  int64_t v = 0;
  while (f >> k) {
    if (k == "VmRSS:") {
      f >> v;
      return v * 1024;
    }
  }
  return 0;
}

struct SimWorker {
  std::unique_ptr<grpc::ClientContext> ctx;
  std::unique_ptr<grpc::ClientReader<pb::ConnectResponse>> stream;
  std::string id, session;
};

}  // namespace

int DispatchBench(const DispatchBenchOptions& o) {
  const std::string data = o.out_dir + "/dispatch-data";
  std::error_code ec;
  fs::remove_all(data, ec);
  ServiceOptions so;
  so.data_dir = data;
  auto service = RenderService::Create(so);
  if (!service.ok()) {
    std::fprintf(stderr, "%s\n", std::string(service.status().message()).c_str());
    return 1;
  }
  std::string addr;
  auto rpc = RpcServer::Start(service->get(), {"127.0.0.1:0", "", ""},
                              std::make_unique<Authorizer>("", ""), &addr);
  if (!rpc.ok()) {
    std::fprintf(stderr, "%s\n", std::string(rpc.status().message()).c_str());
    return 1;
  }
  (*service)->Start();
  const int64_t rss0 = RssBytes();

  // Sessions: one per simulated worker, over a few channels (as many as client threads).
  std::vector<std::shared_ptr<grpc::Channel>> channels;
  std::vector<std::unique_ptr<pb::WorkerService::Stub>> stubs;
  for (int t = 0; t < o.threads; ++t) {
    grpc::ChannelArguments args;
    args.SetInt("grpc.channel_id", t);  // distinct channels, not one shared subchannel
    channels.push_back(grpc::CreateCustomChannel(addr, grpc::InsecureChannelCredentials(), args));
    stubs.push_back(pb::WorkerService::NewStub(channels.back()));
  }
  std::vector<SimWorker> workers(o.workers);
  for (int i = 0; i < o.workers; ++i) {
    SimWorker& w = workers[i];
    pb::ConnectRequest req;
    req.set_kind(i % 2 ? pb::WORKER_KIND_TRACER : pb::WORKER_KIND_BAKER);
    req.set_gl_renderer("simulated");
    req.set_threads(1);
    req.set_hostname("sim");
    req.set_version(BuildVersion());
    w.ctx = std::make_unique<grpc::ClientContext>();
    w.stream = stubs[i % o.threads]->Connect(w.ctx.get(), req);
    pb::ConnectResponse first;
    if (!w.stream->Read(&first)) {
      std::fprintf(stderr, "simulated worker %d could not connect\n", i);
      return 1;
    }
    w.id = first.worker_id();
    w.session = first.session();
  }
  const int64_t rss_connected = RssBytes();
  auto job = testing::CreateNoopJob(service->get(), o.tasks, 0);
  if (!job.ok()) return 1;

  std::atomic<int64_t> done{0}, lease_calls{0}, empty_leases{0};
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> threads;
  for (int t = 0; t < o.threads; ++t)
    threads.emplace_back([&, t] {
      while (done.load() < o.tasks) {
        for (int i = t; i < o.workers && done.load() < o.tasks; i += o.threads) {
          grpc::ClientContext ctx;
          pb::LeaseTasksRequest lr;
          lr.set_worker_id(workers[i].id);
          lr.set_session(workers[i].session);
          lr.set_max_tasks(o.batch);
          pb::LeaseTasksResponse leased;
          if (!stubs[t]->LeaseTasks(&ctx, lr, &leased).ok()) continue;
          ++lease_calls;
          if (leased.tasks_size() == 0) {
            ++empty_leases;
            continue;
          }
          grpc::ClientContext cctx;
          pb::CompleteTasksRequest cr;
          cr.set_worker_id(workers[i].id);
          cr.set_session(workers[i].session);
          for (const pb::Task& task : leased.tasks()) {
            pb::TaskOutcome* out = cr.add_outcomes();
            out->set_job_id(task.job_id());
            out->set_task_id(task.task_id());
          }
          pb::CompleteTasksResponse resp;
          if (stubs[t]->CompleteTasks(&cctx, cr, &resp).ok())
            for (bool a : resp.accepted()) done += a;
        }
      }
    });
  for (std::thread& t : threads) t.join();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const int64_t rss_end = RssBytes();
  auto counts = (*service)->jobs()->TaskCounts(*job);
  const int64_t stored_done = counts.ok() ? (*counts)[static_cast<int>(TaskState::kDone)] : -1;
  for (SimWorker& w : workers) w.ctx->TryCancel();
  for (SimWorker& w : workers) (void)w.stream->Finish();
  (*rpc)->Shutdown(1);
  (*service)->Shutdown();

  const double rate = o.tasks / seconds;
  char line[1024];
  std::snprintf(line, sizeof(line),
                "cpu=\"%s\" workers=%d tasks=%d batch=%d client_threads=%d seconds=%.3f "
                "lease_calls=%lld empty_leases=%lld done_in_store=%lld rss_start_mb=%.1f "
                "rss_connected_mb=%.1f rss_end_mb=%.1f\ndispatches_per_second=%.0f\n",
                CpuModel().c_str(), o.workers, o.tasks, o.batch, o.threads, seconds,
                static_cast<long long>(lease_calls.load()),
                static_cast<long long>(empty_leases.load()), static_cast<long long>(stored_done),
                rss0 / 1e6, rss_connected / 1e6, rss_end / 1e6, rate);
  std::fputs(line, stdout);
  std::ofstream(o.out_dir + "/dispatch.txt") << line;
  fs::remove_all(data, ec);
  return stored_done == o.tasks ? 0 : 1;
}

}  // namespace rad
