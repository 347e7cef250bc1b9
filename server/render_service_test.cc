// The server's planner and worker rules without GL: bad submissions rejected with the field
// named (client checks bypassed), a job's bake pinned to the first baker's GL renderer, a
// worker that keeps failing a job's tasks stops getting them and bounded retries fail the job
// with a clear error, retention, and the gRPC health service.
#include "server/render_service.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <thread>

#include <grpcpp/generic/generic_stub.h>
#include <gtest/gtest.h>

#include "core/util/clock.h"
#include "rpc/auth.h"
#include "rpc/convert.h"
#include "rpc/task_codec.h"
#include "server/grpc_services.h"
#include "server/retention.h"
#include "server/service_test_util.h"
#include "server/web/metrics_http.h"
#include "testing/noop_jobs.h"

namespace rad {
namespace {

namespace fs = std::filesystem;
namespace pb = radiosity::v1;

// Submits take turns to load their scenes: with --max-concurrent-submits 1, four clients that
// submit a 100k-triangle scene (tens of milliseconds to parse) at once are loaded one by one,
// and every job is accepted.
TEST(RenderService, ConcurrentSubmitsLoadTheirScenesInTurn) {
  ServiceOptions o;
  o.data_dir = DataDir("submit_turns");
  o.max_concurrent_submits = 1;
  auto s = *RenderService::Create(o);
  std::string obj = "mtllib m.mtl\nusemtl l\n";
  for (int i = 0; i < 50000; ++i) {
    const float x = static_cast<float>(i % 250), y = static_cast<float>(i / 250);
    absl::StrAppend(&obj, "v ", x, " ", y, " 0\nv ", x + 1, " ", y, " 0\nv ", x + 1, " ", y + 1,
                    " 0\nv ", x, " ", y + 1, " 0\nf -4 -3 -2\nf -4 -2 -1\n");
  }
  pb::SubmitJobRequest req = Request(s.get());
  *req.mutable_files(0)->mutable_digest() = ToProto(*s->blobs()->Put(obj));
  req.mutable_spec()->mutable_bake()->set_texel_size(5);
  std::vector<std::thread> clients;
  std::atomic<int> accepted{0};
  for (int i = 0; i < 4; ++i) clients.emplace_back([&] { accepted += s->Submit(req).ok(); });
  for (std::thread& t : clients) t.join();
  EXPECT_EQ(accepted.load(), 4);
  EXPECT_EQ(s->SubmitsLoadingPeak(), 1);
  s->Shutdown();
}

TEST(RenderService, RejectsBadSubmissionsNamingTheField) {
  ServiceOptions o;
  o.data_dir = DataDir("bad");
  auto s = *RenderService::Create(o);
  s->Start();
  auto code = [&](const pb::SubmitJobRequest& r) { return s->Submit(r).status(); };
  pb::SubmitJobRequest r = Request(s.get());
  r.mutable_files(1)->set_name("../m.mtl");
  EXPECT_EQ(code(r).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(code(r).message().find("files[1].name"), std::string::npos) << code(r);
  r = Request(s.get());
  r.mutable_files(1)->set_name("/etc/passwd");
  EXPECT_EQ(code(r).code(), absl::StatusCode::kInvalidArgument);
  r = Request(s.get());
  r.mutable_files(1)->set_name("room.obj");
  EXPECT_NE(code(r).message().find("appears twice"), std::string::npos) << code(r);
  r = Request(s.get());
  r.set_scene("other.obj");
  EXPECT_NE(code(r).message().find("scene"), std::string::npos) << code(r);
  r = Request(s.get());
  r.mutable_files(1)->mutable_digest()->set_sha256(std::string(64, 'a'));
  EXPECT_EQ(code(r).code(), absl::StatusCode::kFailedPrecondition) << code(r);
  r = Request(s.get());
  r.mutable_files()->RemoveLast();  // the MTL (with the emitter) is not submitted
  EXPECT_EQ(code(r).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(code(r).message().find("must be submitted"), std::string::npos) << code(r);
  // A material library outside the job's directory, named as tinyobjloader unescapes it
  // (another job's input; the client's name check bypassed).
  for (const char* lib : {"mtllib ..\\/..\\/..\\/..\\/job-1\\/input\\/m.mtl\n",
                          "mtllib\t../../../../job-1/input/m.mtl\n"}) {
    r = Request(s.get());
    *r.mutable_files(0)->mutable_digest() = ToProto(*s->blobs()->Put(lib + std::string(kObj)));
    EXPECT_EQ(code(r).code(), absl::StatusCode::kInvalidArgument) << lib << code(r);
    EXPECT_NE(code(r).message().find("outside the scene's directory"), std::string::npos)
        << code(r);
  }
  r = Request(s.get());
  r.mutable_spec()->mutable_image()->set_width(0);
  EXPECT_NE(code(r).message().find("image.width"), std::string::npos) << code(r);
  EXPECT_TRUE(s->ListJobs({})->empty());
  EXPECT_TRUE(s->Submit(Request(s.get())).ok());
  s->Shutdown();
}

// A started service whose tasks get 3 leases and whose workers stop getting a job after
// failing 2 of its tasks.
std::unique_ptr<RenderService> StartWithRetries(const std::string& name) {
  ServiceOptions o;
  o.data_dir = DataDir(name);
  o.max_attempts = 3;
  o.worker_job_failures = 2;
  auto s = *RenderService::Create(o);
  s->Start();
  return s;
}

TEST(RenderService, PinsABakeToOneGlRendererAndSkipsFailingWorkers) {
  auto s = StartWithRetries("pin");
  auto job = *s->Submit(Request(s.get()));
  const std::string a = s->workers()->Connect(Baker("renderer A"))->id;
  const std::string b = s->workers()->Connect(Baker("renderer B"))->id;
  const std::string a2 = s->workers()->Connect(Baker("renderer A"))->id;
  auto first = LeaseSoon(s.get(), a);
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(first[0].job_id(), job.id());
  ASSERT_EQ(first[0].payload_case(), pb::Task::kGather);
  EXPECT_EQ(s->GetJob(job.id())->gl_renderer(), "renderer A");
  EXPECT_TRUE(s->workers()->Lease(b, 4)->empty())
      << "a baker of another renderer must not get the job";
  // Worker a fails its task twice: it stops getting the job; a2 (same renderer) gets it.
  ASSERT_TRUE(s->workers()->Fail(a, job.id(), first[0].task_id(), "driver crash", false).ok());
  auto again = LeaseSoon(s.get(), a);
  ASSERT_EQ(again.size(), 1u);
  EXPECT_EQ(again[0].attempt(), 2);
  ASSERT_TRUE(s->workers()->Fail(a, job.id(), again[0].task_id(), "driver crash", false).ok());
  EXPECT_TRUE(s->workers()->Lease(a, 4)->empty())
      << "a worker that keeps failing must stop getting tasks";
  auto third = LeaseSoon(s.get(), a2);
  ASSERT_FALSE(third.empty());
  EXPECT_EQ(third[0].attempt(), 3);
  // The last attempt fails too: the job fails, naming the task and the reason.
  ASSERT_TRUE(s->workers()->Fail(a2, job.id(), third[0].task_id(), "driver crash", false).ok());
  WaitUntilFailed(s.get(), job.id());
  const pb::Job failed = *s->GetJob(job.id());
  EXPECT_EQ(failed.state(), pb::JOB_STATE_FAILED);
  EXPECT_NE(failed.error().find("failed 3 times"), std::string::npos) << failed.error();
  EXPECT_NE(failed.error().find("driver crash"), std::string::npos) << failed.error();
  s->Shutdown();
}

// The only baker fails two tasks of a job (a spec error every attempt would hit): no
// connected worker may take the job, so it fails with the worker's error instead of waiting.
TEST(RenderService, FailsAJobNoWorkerMayTake) {
  auto s = StartWithRetries("stranded");
  auto job = *s->Submit(Request(s.get()));
  const std::string a = s->workers()->Connect(Baker("r"))->id;
  auto first = LeaseSoon(s.get(), a);
  ASSERT_EQ(first.size(), 1u);
  ASSERT_TRUE(s->workers()->Fail(a, job.id(), first[0].task_id(), "bad spec", false).ok());
  EXPECT_NE(s->GetJob(job.id())->state(), pb::JOB_STATE_FAILED) << "one failure is retried";
  auto again = LeaseSoon(s.get(), a);
  ASSERT_EQ(again.size(), 1u);
  ASSERT_TRUE(s->workers()->Fail(a, job.id(), again[0].task_id(), "bad spec", false).ok());
  WaitUntilFailed(s.get(), job.id());
  const pb::Job failed = *s->GetJob(job.id());
  EXPECT_NE(
      failed.error().find("every connected baker failed 2 tasks of this job; the last, from " + a +
                          ": bad spec"),
      std::string::npos)
      << failed.error();
  s->Shutdown();
}

// A result that does not hold the task's points, or holds a NaN, is the worker's failed
// attempt: not recorded, the task goes to another worker; a valid result is recorded.
TEST(RenderService, RejectsMalformedOrNonFiniteResultsAsFailedAttempts) {
  ServiceOptions o;
  o.data_dir = DataDir("reject");
  o.max_attempts = 3;
  auto s = *RenderService::Create(o);
  s->Start();
  auto job = *s->Submit(Request(s.get()));
  const std::string a = s->workers()->Connect(Baker("r"))->id;
  const std::string b = s->workers()->Connect(Baker("r"))->id;
  const std::string c = s->workers()->Connect(Baker("r"))->id;
  auto result = [](const pb::Task& t, float h, int extra_points) {
    const size_t n = UnpackPoints(t.gather().points())->size() + extra_points;
    std::vector<GatherValue> v(n);
    for (GatherValue& x : v) x.h = vec3(h);
    pb::GatherResult r;
    r.set_values(PackValues(v));
    return r.SerializeAsString();
  };
  auto complete = [&](const std::string& w, const pb::Task& t, const std::string& r) {
    auto accepted = s->workers()->Complete(w, {{job.id(), t.task_id(), w, r}});
    EXPECT_TRUE(accepted.ok()) << accepted.status();
    return accepted.ok() && accepted->size() == 1 && (*accepted)[0];
  };
  auto first = LeaseSoon(s.get(), a);
  ASSERT_EQ(first.size(), 1u);
  EXPECT_FALSE(complete(a, first[0], result(first[0], std::nanf(""), 0))) << "NaN recorded";
  auto second = LeaseSoon(s.get(), b);
  ASSERT_EQ(second.size(), 1u);
  EXPECT_EQ(second[0].task_id(), first[0].task_id()) << "the rejected task is queued again";
  EXPECT_EQ(second[0].attempt(), 2);
  EXPECT_FALSE(complete(b, second[0], result(second[0], 0.5f, 1))) << "a value too many recorded";
  auto third = LeaseSoon(s.get(), c);
  ASSERT_EQ(third.size(), 1u);
  EXPECT_EQ(third[0].attempt(), 3);
  EXPECT_FALSE(complete(c, third[0], result(third[0], -1.0f, 0))) << "negative H recorded";
  // Three rejected attempts: the job fails, naming why.
  WaitUntilFailed(s.get(), job.id());
  const pb::Job failed = *s->GetJob(job.id());
  EXPECT_EQ(failed.state(), pb::JOB_STATE_FAILED);
  EXPECT_NE(failed.error().find("result rejected"), std::string::npos) << failed.error();
  // A valid result is recorded.
  auto job2 = *s->Submit(Request(s.get()));
  const std::string d = s->workers()->Connect(Baker("r"))->id;
  auto t = LeaseSoon(s.get(), d);
  ASSERT_EQ(t.size(), 1u);
  ASSERT_EQ(t[0].job_id(), job2.id());
  auto ok = s->workers()->Complete(d, {{job2.id(), t[0].task_id(), d, result(t[0], 0.5f, 0)}});
  ASSERT_TRUE(ok.ok());
  EXPECT_TRUE((*ok)[0]);
  s->Shutdown();
}

TEST(RenderService, OneServerPerDataDirectory) {
  ServiceOptions o;
  o.data_dir = DataDir("lock");
  auto first = RenderService::Create(o);
  ASSERT_TRUE(first.ok()) << first.status();
  auto second = RenderService::Create(o);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(second.status().message().find("in use by another rad-server (pid " +
                                           std::to_string(getpid()) + ")"),
            std::string::npos)
      << second.status();
  first->reset();
  EXPECT_TRUE(RenderService::Create(o).ok()) << "the lock goes with the service";
}

TEST(Auth, LoopbackAddressesAreIpLiteralsOrLocalhost) {
  for (const char* a :
       {"unix:/tmp/s.sock", "127.0.0.1:5000", "127.1.2.3:1", "localhost:80", "[::1]:5000"})
    EXPECT_TRUE(IsLocalAddress(a)) << a;
  for (const char* a :
       {"127.evil.example:5000", "0.0.0.0:5000", "10.0.0.1:1", "[::]:5000",
        "localhost.evil.example:1", "128.0.0.1:1", "example.com:443", "127.0.0.1", "[::1]"})
    EXPECT_FALSE(IsLocalAddress(a)) << a;
}

TEST(RenderService, HandedBackTasksKeepTheirAttemptsAndDisconnectRequeues) {
  ServiceOptions o;
  o.data_dir = DataDir("handback");
  auto s = *RenderService::Create(o);
  s->Start();
  const std::string job = *testing::CreateNoopJob(s.get(), 2, 0);
  const std::string w = s->workers()->Connect(Baker("r"))->id;
  auto t = *s->workers()->Lease(w, 1);
  ASSERT_EQ(t.size(), 1u);
  ASSERT_TRUE(s->workers()->Fail(w, job, t[0].task_id(), "SIGTERM", true).ok());
  t = *s->workers()->Lease(w, 2);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].attempt(), 1) << "a hand-back must not use an attempt";
  s->workers()->Disconnect(w);  // the connection dropped: both leases go back at once
  const std::string w2 = s->workers()->Connect(Baker("r"))->id;
  EXPECT_EQ(s->workers()->Lease(w2, 4)->size(), 2u);
  EXPECT_EQ(s->workers()->Lease(w, 1).status().code(), absl::StatusCode::kNotFound);
  s->Shutdown();
}

TEST(RenderService, RetentionRemovesFinishedJobsAndUnreferencedBlobs) {
  ServiceOptions o;
  o.data_dir = DataDir("retention");
  o.retention_seconds = 0.05;
  auto s = *RenderService::Create(o);
  s->Start();
  const BlobDigest orphan = *s->blobs()->Put("an upload nobody submitted");
  // Older than the queued job below (blobs written while a job runs are kept: the next test).
  fs::last_write_time(*s->blobs()->PathOf(orphan),
                      fs::file_time_type::clock::now() - std::chrono::seconds(10));
  auto live = *s->Submit(Request(s.get()));  // queued, no workers: its files stay
  const std::string done = *testing::CreateNoopJob(s.get(), 1, 0);
  ASSERT_TRUE(s->jobs()->SetJobState(done, JobState::kSucceeded, "").ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_GE(s->RunRetention(), 1);
  EXPECT_EQ(s->jobs()->GetJob(done).status().code(), absl::StatusCode::kNotFound);
  EXPECT_FALSE(s->blobs()->Contains(orphan));
  EXPECT_TRUE(s->GetJob(live.id()).ok());
  pb::SubmitJobRequest req = Request(s.get());
  for (const pb::SceneFile& f : req.files())
    EXPECT_TRUE(s->blobs()->Contains(FromProto(f.digest())));
  s->Shutdown();
}

// A blob that only a running job's tasks name (a bake context, a pass's lightmap) outlives the
// retention time while the job runs; so does an old blob the job reuses (Put refreshes it).
TEST(RenderService, RetentionKeepsWhatRunningJobsMayUse) {
  ServiceOptions o;
  o.data_dir = DataDir("retention_running");
  auto s = *RenderService::Create(o);
  const BlobDigest old_unused = *s->blobs()->Put("written before the job, never used again");
  const BlobDigest old_reused = *s->blobs()->Put("written before the job, reused by it");
  const auto before = fs::file_time_type::clock::now() - std::chrono::seconds(10);
  for (const BlobDigest& d : {old_unused, old_reused})
    fs::last_write_time(*s->blobs()->PathOf(d), before);
  const std::string running = s->Submit(Request(s.get()))->id();  // not started: stays queued
  const BlobDigest context = *s->blobs()->Put("a bake context only the job's tasks name");
  ASSERT_EQ(*s->blobs()->Put("written before the job, reused by it"), old_reused);
  // Two hours later with a one-hour retention, the job still running.
  const double later = UnixNow() + 7200;
  const std::string jobs_dir = (fs::path(o.data_dir) / "jobs").string();
  RunRetention(s->jobs(), s->blobs(), jobs_dir, 3600, later);
  EXPECT_FALSE(s->blobs()->Contains(old_unused));
  EXPECT_TRUE(s->blobs()->Contains(context)) << "written while the job runs";
  EXPECT_TRUE(s->blobs()->Contains(old_reused)) << "reused by the running job";
  // Once the job has ended, its unreferenced blobs age out.
  ASSERT_TRUE(s->jobs()->SetJobState(running, JobState::kSucceeded, "").ok());
  RunRetention(s->jobs(), s->blobs(), jobs_dir, 3600, later);
  EXPECT_FALSE(s->blobs()->Contains(context));
}

// Kubernetes probes (kubelet's gRPC probe) send no token: the health service must answer
// on a server that requires tokens for everything else.
TEST(RpcServer, ServesTheStandardHealthServiceWithoutAToken) {
  ServiceOptions o;
  o.data_dir = DataDir("health");
  auto s = *RenderService::Create(o);
  std::string addr;
  auto rpc = RpcServer::Start(
      s.get(), {"127.0.0.1:0", "", ""},
      std::make_unique<Authorizer>("client-token-0123456789", "worker-token-0123456789"), &addr);
  ASSERT_TRUE(rpc.ok()) << rpc.status();
  s->Start();
  grpc::GenericStub stub(grpc::CreateChannel(addr, grpc::InsecureChannelCredentials()));
  grpc::ClientContext ctx;
  grpc::Slice empty("");  // HealthCheckRequest{service: ""} serializes to no bytes
  grpc::ByteBuffer request(&empty, 1), response;
  std::mutex mu;
  std::condition_variable cv;
  bool finished = false;
  grpc::Status status;
  stub.UnaryCall(&ctx, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request, &response,
                 [&](grpc::Status st) {
                   std::lock_guard<std::mutex> lock(mu);
                   status = st;
                   finished = true;
                   cv.notify_all();
                 });
  {
    std::unique_lock<std::mutex> lock(mu);
    cv.wait_for(lock, std::chrono::seconds(10), [&] { return finished; });
  }
  ASSERT_TRUE(finished);
  ASSERT_TRUE(status.ok()) << status.error_message();
  std::vector<grpc::Slice> slices;
  ASSERT_TRUE(response.Dump(&slices).ok());
  std::string bytes;
  for (const grpc::Slice& sl : slices)
    bytes.append(reinterpret_cast<const char*>(sl.begin()), sl.size());
  EXPECT_EQ(bytes, std::string("\x08\x01", 2)) << "HealthCheckResponse{status: SERVING}";
  // ... while the job service, on the same channel, refuses the call without a token.
  auto jobs =
      pb::JobService::NewStub(grpc::CreateChannel(addr, grpc::InsecureChannelCredentials()));
  grpc::ClientContext jctx;
  pb::ListJobsRequest lreq;
  pb::ListJobsResponse lresp;
  EXPECT_EQ(jobs->ListJobs(&jctx, lreq, &lresp).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  (*rpc)->Shutdown(1);
  s->Shutdown();
}

std::string HttpGet(const std::string& addr, const std::string& path) {
  const size_t colon = addr.rfind(':');
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_port = htons(static_cast<uint16_t>(std::stoi(addr.substr(colon + 1))));
  inet_pton(AF_INET, addr.substr(0, colon).c_str(), &sa.sin_addr);
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (connect(fd, reinterpret_cast<sockaddr*>(&sa), sizeof(sa)) != 0) {
    close(fd);
    return "";
  }
  const std::string req = "GET " + path + " HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
  (void)!write(fd, req.data(), req.size());
  std::string out;
  char buf[4096];
  ssize_t n;
  while ((n = read(fd, buf, sizeof(buf))) > 0) out.append(buf, static_cast<size_t>(n));
  close(fd);
  return out;
}

TEST(Metrics, PrometheusTextIsWellFormedAndCounts) {
  ServiceOptions o;
  o.data_dir = DataDir("metrics");
  auto s = *RenderService::Create(o);
  s->Start();
  const std::string job = *testing::CreateNoopJob(s.get(), 3, 0);
  const std::string w = s->workers()->Connect(Baker("r"))->id;
  auto t = *s->workers()->Lease(w, 3);
  ASSERT_EQ(t.size(), 3u);
  ASSERT_TRUE(
      s->workers()->Complete(w, {{job, t[0].task_id(), w, ""}, {job, t[1].task_id(), w, ""}}).ok());
  ASSERT_TRUE(s->workers()->Fail(w, job, t[2].task_id(), "boom", false).ok());
  std::string addr;
  auto http = MetricsHttpServer::Start(
      "127.0.0.1:0", [&] { return s->MetricsText(); }, &addr);
  ASSERT_TRUE(http.ok()) << http.status();
  // Three clients that connect and send nothing do not hold the endpoint: a scrape is answered
  // at once (a one-connection server waited 5 s for each of them).
  std::vector<int> silent;
  for (int i = 0; i < 3; ++i) {
    const size_t colon = addr.rfind(':');
    sockaddr_in sa{};
    sa.sin_family = AF_INET;
    sa.sin_port = htons(static_cast<uint16_t>(std::stoi(addr.substr(colon + 1))));
    inet_pton(AF_INET, addr.substr(0, colon).c_str(), &sa.sin_addr);
    silent.push_back(socket(AF_INET, SOCK_STREAM, 0));
    ASSERT_EQ(connect(silent.back(), reinterpret_cast<sockaddr*>(&sa), sizeof(sa)), 0);
  }
  const auto t0 = std::chrono::steady_clock::now();
  const std::string resp = HttpGet(addr, "/metrics");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 4.0);
  for (int fd : silent) close(fd);
  ASSERT_EQ(resp.rfind("HTTP/1.1 200 OK\r\n", 0), 0u) << resp;
  EXPECT_NE(resp.find("Content-Type: text/plain; version=0.0.4"), std::string::npos);
  const std::string body = resp.substr(resp.find("\r\n\r\n") + 4);
  // Every line: a HELP/TYPE comment or `name{labels} value` (the text exposition format).
  const std::regex sample(
      R"(^[a-zA-Z_:][a-zA-Z0-9_:]*(\{([a-zA-Z_][a-zA-Z0-9_]*="[^"]*",?)*\})? (-?[0-9.eE+-]+|\+Inf)$)");
  const std::regex comment(R"(^# (HELP|TYPE) [a-zA-Z_:][a-zA-Z0-9_:]* .+$)");
  std::map<std::string, double> values;
  std::istringstream lines(body);
  std::string line;
  int samples = 0;
  while (std::getline(lines, line)) {
    if (line.rfind("#", 0) == 0) {
      EXPECT_TRUE(std::regex_match(line, comment)) << line;
      continue;
    }
    ASSERT_TRUE(std::regex_match(line, sample)) << line;
    const size_t sp = line.rfind(' ');
    values[line.substr(0, sp)] = std::stod(line.substr(sp + 1));
    ++samples;
  }
  EXPECT_GT(samples, 15);
  EXPECT_EQ(values["rad_tasks_leased_total"], 3);
  EXPECT_EQ(values["rad_tasks_completed_total"], 2);
  EXPECT_EQ(values["rad_tasks_failed_total"], 1);
  EXPECT_EQ(values["rad_tasks_retried_total"], 1);  // the failed task went back to the queue
  EXPECT_EQ(values["rad_tasks_handed_back_total"], 0);
  EXPECT_EQ(values["rad_workers{kind=\"baker\"}"], 1);
  EXPECT_EQ(values["rad_workers{kind=\"tracer\"}"], 0);
  EXPECT_TRUE(values.count("rad_tasks{kind=\"gather\",state=\"queued\"}"));
  EXPECT_EQ(HttpGet(addr, "/nothing").rfind("HTTP/1.1 404", 0), 0u);
  EXPECT_EQ(HttpGet(addr, "/healthz").rfind("HTTP/1.1 200", 0), 0u);
  http->reset();
  s->Shutdown();
}

// What grpcurl does first: ServerReflectionInfo with list_services.
TEST(RpcServer, ServesReflectionListingTheServices) {
  ServiceOptions o;
  o.data_dir = DataDir("reflection");
  auto s = *RenderService::Create(o);
  std::string addr;
  auto rpc = RpcServer::Start(s.get(), {"127.0.0.1:0", "", ""},
                              std::make_unique<Authorizer>("", ""), &addr);
  ASSERT_TRUE(rpc.ok()) << rpc.status();
  grpc::GenericStub stub(grpc::CreateChannel(addr, grpc::InsecureChannelCredentials()));
  grpc::CompletionQueue cq;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  auto call =
      stub.PrepareCall(&ctx, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", &cq);
  void* tag = nullptr;
  bool ok = false;
  auto step = [&](int want) {
    EXPECT_TRUE(cq.Next(&tag, &ok));
    EXPECT_EQ(tag, reinterpret_cast<void*>(want));
    return ok;
  };
  call->StartCall(reinterpret_cast<void*>(1));
  ASSERT_TRUE(step(1));
  // ServerReflectionRequest{list_services: ""}: field 7, length 0.
  grpc::Slice req(std::string("\x3a\x00", 2));
  grpc::ByteBuffer request(&req, 1), response;
  call->Write(request, reinterpret_cast<void*>(2));
  ASSERT_TRUE(step(2));
  call->Read(&response, reinterpret_cast<void*>(3));
  ASSERT_TRUE(step(3));
  std::vector<grpc::Slice> slices;
  ASSERT_TRUE(response.Dump(&slices).ok());
  std::string bytes;
  for (const grpc::Slice& sl : slices)
    bytes.append(reinterpret_cast<const char*>(sl.begin()), sl.size());
  for (const char* name : {"radiosity.v1.JobService", "radiosity.v1.BlobService",
                           "radiosity.v1.WorkerService", "grpc.health.v1.Health"})
    EXPECT_NE(bytes.find(name), std::string::npos) << name;
  call->WritesDone(reinterpret_cast<void*>(4));
  step(4);
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(5));
  step(5);
  EXPECT_TRUE(status.ok()) << status.error_message();
  (*rpc)->Shutdown(1);
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) {
  }
}

}  // namespace
}  // namespace rad
