// rad: the thin client of the render service (docs/cli.md).
//   rad render SCENE [--spec SPEC.json] [--camera NAME] --out DIR [--workers N] [--http HOST:PORT]
//   rad submit SCENE [--spec SPEC.json] [--camera NAME] [--priority P]  (prints the job id last)
//   rad watch JOB        exit 0 succeeded, 1 failed, 3 cancelled, 2 usage/connection error
//   rad fetch JOB --out DIR
//   rad list | rad cancel JOB | rad workers
// --server ADDR (or RAD_SERVER) for all but render; --json for scripts.
// Exit codes otherwise (core/util/exit_codes.h): 0 success; 1 bad input or a failed job; 2 usage
// or connection error; 3 internal error.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include <google/protobuf/util/json_util.h>
#include <CLI/CLI.hpp>

#include "absl/strings/str_cat.h"
#include "client/client.h"
#include "core/scene/job_spec.h"
#include "core/util/crash.h"
#include "core/util/exit_codes.h"
#include "core/util/sysinfo.h"
#include "rpc/auth.h"
#include "rpc/convert.h"

namespace fs = std::filesystem;
namespace pb = radiosity::v1;

namespace {

struct Global {
  std::string server, token_file, tls_ca, tls_name;
  bool insecure = false;
  bool json = false;
  bool quiet = false;
};

std::string ToJson(const google::protobuf::Message& m) {
  std::string out;
  google::protobuf::util::JsonPrintOptions o;
  o.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(m, &out, o);
  return out;
}

// The warnings of a fetched job's report.json (the scene loader's, and the image's `view`:
// mostly background or back faces), on stderr: a black or empty image says why.
void PrintReportWarnings(const std::string& dir, const char* what) {
  std::ifstream in(std::filesystem::path(dir) / "report.json");
  const nlohmann::json r = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (!r.is_object()) return;
  auto print = [&](const nlohmann::json& list) {
    if (!list.is_array()) return;
    for (const auto& w : list)
      if (w.is_string())
        std::fprintf(stderr, "rad %s: warning: %s\n", what, w.get<std::string>().c_str());
  };
  if (r.contains("warnings")) print(r["warnings"]);
  if (r.contains("image") && r["image"].is_object() && r["image"].contains("view") &&
      r["image"]["view"].is_object() && r["image"]["view"].contains("warnings"))
    print(r["image"]["view"]["warnings"]);
}

int Fail(const absl::Status& st, const char* what) {
  std::fprintf(stderr, "rad%s%s: %s\n", *what ? " " : "", what, std::string(st.message()).c_str());
  if (st.code() == absl::StatusCode::kUnavailable ||
      st.code() == absl::StatusCode::kDeadlineExceeded)
    return 2;
  return rad::ExitCodeFor(st);
}

absl::StatusOr<std::shared_ptr<grpc::Channel>> Channel(const Global& g) {
  if (g.server.empty())
    return absl::InvalidArgumentError("--server ADDR (or RAD_SERVER) is required");
  std::string token;
  if (!g.token_file.empty()) {
    auto t = rad::ReadTokenFile(g.token_file);
    if (!t.ok()) return t.status();
    token = *t;
  }
  std::string ca;
  if (!g.tls_ca.empty()) {
    auto pem = rad::ReadCaFile(g.tls_ca);
    if (!pem.ok()) return pem.status();
    ca = *pem;
  }
  if (auto st =
          rad::CheckTokenTransport(g.server, !token.empty(), !ca.empty(), g.insecure, "--tls-ca");
      !st.ok())
    return st;
  return rad::MakeChannel(g.server, token, ca, g.tls_name);
}

// Progress on a terminal: one rewritten line with a bar; otherwise a line per change (at most
// one per second).
class ProgressPrinter {
 public:
  explicit ProgressPrinter(bool quiet) : tty_(isatty(2)), quiet_(quiet) {}
  void operator()(const pb::Job& j) {
    if (quiet_) return;
    const std::string line = rad::ProgressLine(j);
    if (tty_) {
      const pb::Progress& p = j.progress();
      double f = 0;
      if (p.stage() == "trace" && p.tiles_total() > 0) f = double(p.tiles_done()) / p.tiles_total();
      if (p.stage() == "bake" && p.texels_total() > 0)
        f = double(p.texels_done()) / p.texels_total();
      const int n = static_cast<int>(f * 20);
      std::fprintf(stderr, "\r[%s%s] %-100.100s", std::string(n, '#').c_str(),
                   std::string(20 - n, ' ').c_str(), line.c_str());
      if (rad::IsTerminal(j.state())) std::fprintf(stderr, "\n");
      std::fflush(stderr);
      return;
    }
    const auto now = std::chrono::steady_clock::now();
    const bool end = rad::IsTerminal(j.state());
    if (line != last_ && (end || now - last_time_ > std::chrono::seconds(1))) {
      std::fprintf(stderr, "%s\n", line.c_str());
      last_ = line;
      last_time_ = now;
    }
  }

 private:
  bool tty_, quiet_;
  std::string last_;
  std::chrono::steady_clock::time_point last_time_{};
};

int WatchExit(const pb::Job& j) {
  switch (j.state()) {
    case pb::JOB_STATE_SUCCEEDED:
      return 0;
    case pb::JOB_STATE_CANCELLED:
      return 3;
    default:
      return 1;
  }
}

// --- The embedded service of `rad render` ---

struct Child {
  pid_t pid = -1;
  std::string name, log;
};

absl::StatusOr<Child> Spawn(const std::string& name, const std::vector<std::string>& args,
                            const std::string& log) {
  Child c;
  c.name = name;
  c.log = log;
  c.pid = fork();
  if (c.pid < 0) return absl::InternalError("fork failed");
  if (c.pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      close(fd);
    }
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return c;
}

void StopChildren(std::vector<Child>* children) {
  for (const Child& c : *children) kill(c.pid, SIGTERM);
  for (int i = 0; i < 100; ++i) {
    bool any = false;
    for (Child& c : *children)
      if (c.pid > 0) {
        if (waitpid(c.pid, nullptr, WNOHANG) == c.pid)
          c.pid = -1;
        else
          any = true;
      }
    if (!any) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  for (Child& c : *children)
    if (c.pid > 0) {
      kill(c.pid, SIGKILL);
      waitpid(c.pid, nullptr, 0);
    }
}

void PrintLogTails(const std::vector<Child>& children) {
  for (const Child& c : children) {
    std::ifstream f(c.log);
    std::vector<std::string> lines;
    std::string l;
    while (std::getline(f, l)) lines.push_back(l);
    std::fprintf(stderr, "--- %s (last lines of %s) ---\n", c.name.c_str(), c.log.c_str());
    for (size_t i = lines.size() > 15 ? lines.size() - 15 : 0; i < lines.size(); ++i)
      std::fprintf(stderr, "%s\n", lines[i].c_str());
  }
}

std::atomic<int> g_stop_signal{0};
void OnStopSignal(int sig) { g_stop_signal = sig; }

// The web UI's address from the private server's log (`event=http address=HOST:PORT`), which
// it writes before its ready file.
std::string HttpAddressFromLog(const std::string& log) {
  std::ifstream f(log);
  std::string line;
  const std::string key = "event=http address=";
  while (std::getline(f, line))
    if (const size_t at = line.find(key); at != std::string::npos) {
      const std::string rest = line.substr(at + key.size());
      return rest.substr(0, rest.find(' '));
    }
  return "";
}

int Render(const Global& g, const std::string& scene, const pb::JobSpec& spec,
           const std::string& out, int workers, bool keep_temp, const std::string& http) {
  char tmpl[] = "/tmp/rad-render-XXXXXX";
  if (!mkdtemp(tmpl))
    return Fail(absl::InternalError("cannot create a temporary directory"), "render");
  const std::string tmp = tmpl;
  const fs::path bin = fs::read_symlink("/proc/self/exe").parent_path();
  const std::string sock = "unix:" + tmp + "/server.sock";
  std::vector<Child> children;
  auto cleanup = [&] {
    StopChildren(&children);
    std::error_code ec;
    if (!keep_temp) fs::remove_all(tmp, ec);
  };
  std::vector<std::string> server_args = {(bin / "rad-server").string(),
                                          "--listen",
                                          sock,
                                          "--data",
                                          tmp + "/data",
                                          "--ready-file",
                                          tmp + "/ready"};
  if (!http.empty()) server_args.insert(server_args.end(), {"--http", http});
  auto server = Spawn("rad-server", server_args, tmp + "/server.log");
  if (!server.ok()) return Fail(server.status(), "render");
  children.push_back(*server);
  for (int i = 0; i < 300 && !fs::exists(tmp + "/ready"); ++i) {
    if (waitpid(server->pid, nullptr, WNOHANG) == server->pid) {
      children[0].pid = -1;
      PrintLogTails(children);
      cleanup();
      return Fail(absl::InternalError("rad-server exited at start"), "render");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const std::string web = http.empty() ? "" : HttpAddressFromLog(tmp + "/server.log");
  const int cores = rad::UsableCores();
  for (int i = 0; i < workers; ++i) {
    auto b = Spawn(absl::StrCat("rad-baker ", i),
                   {(bin / "rad-baker").string(), "serve", "--server", sock, "--cache-dir",
                    absl::StrCat(tmp, "/baker-", i)},
                   absl::StrCat(tmp, "/baker-", i, ".log"));
    if (b.ok()) children.push_back(*b);
    auto t = Spawn(absl::StrCat("rad-tracer ", i),
                   {(bin / "rad-tracer").string(), "serve", "--server", sock, "--cache-dir",
                    absl::StrCat(tmp, "/tracer-", i), "--parallel",
                    std::to_string(std::max(1, cores / workers))},
                   absl::StrCat(tmp, "/tracer-", i, ".log"));
    if (t.ok()) children.push_back(*t);
  }
  rad::RadClient client(rad::MakeChannel(sock, ""));
  auto job = client.Submit(scene, spec, 0);
  if (!job.ok()) {
    cleanup();
    return Fail(job.status(), "render");
  }
  if (!web.empty())
    std::fprintf(stderr,
                 "rad render: watch the bake at http://%s/jobs/%s/view (jobs: http://%s/)\n",
                 web.c_str(), job->id().c_str(), web.c_str());
  ProgressPrinter progress(g.quiet);
  auto final_job = client.Watch(
      job->id(), [&](const pb::Job& j) { progress(j); }, 30);
  int code = 0;
  if (!final_job.ok()) {
    PrintLogTails(children);
    code = Fail(final_job.status(), "render");
  } else if (final_job->state() != pb::JOB_STATE_SUCCEEDED) {
    std::fprintf(stderr, "rad render: job %s: %s\n", rad::StateName(final_job->state()),
                 final_job->error().c_str());
    code = 1;
  } else if (auto st = client.Fetch(job->id(), out); !st.ok()) {
    code = Fail(st, "render");
  } else {
    if (g.json) std::printf("%s\n", ToJson(*final_job).c_str());
    PrintReportWarnings(out, "render");
    std::fprintf(stderr, "rad render: wrote %s/image.exr, image.png, lightmaps/, report.json\n",
                 out.c_str());
  }
  if (!web.empty() && code == 0) {
    // The page stays for the user to look at; Ctrl-C (or SIGTERM) ends it.
    std::signal(SIGINT, OnStopSignal);
    std::signal(SIGTERM, OnStopSignal);
    std::fprintf(stderr, "rad render: the web UI stays at http://%s/jobs/%s/view: Ctrl-C to stop\n",
                 web.c_str(), job->id().c_str());
    while (g_stop_signal == 0) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  cleanup();
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  rad::InstallCrashHandler("rad", argc, argv);
  signal(SIGPIPE, SIG_IGN);
  CLI::App app{"rad: render scenes on a rad-server farm (or on this machine: rad render)"};
  app.require_subcommand(1);
  Global g;
  auto connection = [&](CLI::App* c) {
    c->add_option("--server", g.server, "rad-server address: unix:PATH or HOST:PORT")
        ->envname("RAD_SERVER");
    c->add_option("--token-file", g.token_file, "file whose first line is the client token")
        ->envname("RAD_TOKEN_FILE");
    c->add_option("--tls-ca", g.tls_ca, "PEM CA certificate: TLS, verify the server with it");
    c->add_option("--tls-name", g.tls_name, "server name to verify (default: from --server)");
    c->add_flag("--insecure", g.insecure,
                "send the token to a non-loopback server without TLS (it can be read on the way)");
    c->add_flag("--json", g.json, "machine-readable output (protobuf JSON)");
  };
  std::string scene, spec_path, out, job_id, camera;
  int workers = 1, priority = 0;
  bool keep_temp = false;
  auto* render = app.add_subcommand(
      "render", "render a scene on this machine: private rad-server + local workers");
  render->add_option("SCENE", scene, "scene file (.obj, .gltf, .glb)")->required();
  render->add_option("--spec", spec_path, "job spec JSON (radiosity.v1.JobSpec)");
  render->add_option("--out", out, "output directory")->required();
  render->add_option("--camera", camera,
                     "a camera of the scene file by name (the spec's camera.name; default: its "
                     "first camera)");
  render
      ->add_option("--workers", workers,
                   "local bakers and tracers to start, N of each (default 1: one GL device; the "
                   "tracer uses every core)")
      ->check(CLI::Range(1, 64));
  render->add_flag("--json", g.json, "print the finished job as JSON");
  render->add_flag("--quiet", g.quiet, "no progress output");
  render->add_flag("--keep-temp", keep_temp, "keep the private server's directory and logs");
  std::string http;
  render->add_option("--http", http,
                     "serve the web UI at HOST:PORT while rendering (prints the viewer's URL) "
                     "and afterwards until Ctrl-C; loopback only");
  auto* submit = app.add_subcommand("submit", "upload a scene, submit a job, print its id");
  connection(submit);
  submit->add_option("SCENE", scene, "scene file (.obj, .gltf, .glb)")->required();
  submit->add_option("--spec", spec_path, "job spec JSON (radiosity.v1.JobSpec)");
  submit->add_option("--camera", camera,
                     "a camera of the scene file by name (the spec's camera.name; default: its "
                     "first camera)");
  submit->add_option("--priority", priority, "higher runs first, in [-1000, 1000] (default 0)")
      ->check(CLI::Range(-1000, 1000));
  auto* watch = app.add_subcommand("watch", "show a job's progress until it ends");
  connection(watch);
  watch->add_option("JOB", job_id, "job id")->required();
  auto* fetch = app.add_subcommand("fetch", "download a finished job's outputs");
  connection(fetch);
  fetch->add_option("JOB", job_id, "job id")->required();
  fetch->add_option("--out", out, "output directory")->required();
  auto* list = app.add_subcommand("list", "list jobs");
  connection(list);
  auto* cancel = app.add_subcommand("cancel", "cancel a queued or running job");
  connection(cancel);
  cancel->add_option("JOB", job_id, "job id")->required();
  auto* workers_cmd = app.add_subcommand("workers", "list connected workers");
  connection(workers_cmd);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  pb::JobSpec spec;
  if (!spec_path.empty()) {
    auto s = rad::ReadJobSpecFile(spec_path);
    if (!s.ok()) return Fail(s.status(), "");
    spec = *s;
  }
  if (!camera.empty()) spec.mutable_camera()->set_name(camera);
  if (render->parsed()) {
    if (!http.empty() && !rad::IsLocalAddress(http)) {
      std::fprintf(stderr,
                   "rad render: --http %s: a loopback address (127.0.0.1:PORT, [::1]:PORT, "
                   "localhost:PORT): the private server has no token; for a farm use rad-server "
                   "--http\n",
                   http.c_str());
      return 2;
    }
    return Render(g, scene, spec, out, workers, keep_temp, http);
  }

  auto channel = Channel(g);
  if (!channel.ok()) {
    std::fprintf(stderr, "rad: %s\n", std::string(channel.status().message()).c_str());
    return 2;
  }
  rad::RadClient client(*channel);
  if (submit->parsed()) {
    auto job = client.Submit(scene, spec, priority);
    if (!job.ok()) return Fail(job.status(), "submit");
    if (g.json) std::printf("%s\n", ToJson(*job).c_str());
    std::printf("%s\n", job->id().c_str());
    return 0;
  }
  if (watch->parsed()) {
    ProgressPrinter progress(g.json);
    auto job = client.Watch(job_id, [&](const pb::Job& j) {
      if (g.json) std::printf("%s\n", ToJson(j).c_str());
      progress(j);
    });
    if (!job.ok()) {
      Fail(job.status(), "watch");
      return 2;  // the job's outcome is unknown: a connection error
    }
    return WatchExit(*job);
  }
  if (fetch->parsed()) {
    if (auto st = client.Fetch(job_id, out); !st.ok()) return Fail(st, "fetch");
    PrintReportWarnings(out, "fetch");
    return 0;
  }
  if (list->parsed()) {
    auto jobs = client.List();
    if (!jobs.ok()) return Fail(jobs.status(), "list");
    for (const pb::Job& j : *jobs) {
      if (g.json)
        std::printf("%s\n", ToJson(j).c_str());
      else
        std::printf("%-24s %-10s %-8s prio %-5d %s\n", j.id().c_str(), rad::StateName(j.state()),
                    j.progress().stage().c_str(), j.priority(), j.scene().c_str());
    }
    return 0;
  }
  if (cancel->parsed()) {
    auto j = client.Cancel(job_id);
    if (!j.ok()) return Fail(j.status(), "cancel");
    if (g.json) std::printf("%s\n", ToJson(*j).c_str());
    return 0;
  }
  if (workers_cmd->parsed()) {
    auto ws = client.Workers();
    if (!ws.ok()) return Fail(ws.status(), "workers");
    for (const pb::WorkerInfo& w : *ws) {
      if (g.json)
        std::printf("%s\n", ToJson(w).c_str());
      else
        std::printf("%-28s %-7s leased %-3d done %-6lld %s %s\n", w.id().c_str(),
                    w.kind() == pb::WORKER_KIND_BAKER ? "baker" : "tracer", w.leased_tasks(),
                    static_cast<long long>(w.completed_tasks()), w.hostname().c_str(),
                    w.kind() == pb::WORKER_KIND_BAKER ? w.gl_renderer().c_str() : w.cpu().c_str());
    }
    return 0;
  }
  return 2;
}
