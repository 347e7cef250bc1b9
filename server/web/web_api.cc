// The JSON and Server-Sent-Events API of the web UI (server/web/web_server.h lists it).
#include <httplib.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>

#include <google/protobuf/util/json_util.h>
#include <spdlog/spdlog.h>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/scene/scene_files.h"
#include "rpc/convert.h"
#include "server/render_service.h"
#include "server/web/web_server.h"

namespace rad {
namespace {
namespace fs = std::filesystem;
namespace pb = radiosity::v1;

std::string ToJson(const google::protobuf::Message& m) {
  std::string out;
  google::protobuf::util::JsonPrintOptions o;
  o.preserve_proto_field_names = true;  // as `rad --json`
  o.always_print_primitive_fields = true;
  (void)google::protobuf::util::MessageToJsonString(m, &out, o);
  return out;
}

int HttpCode(absl::StatusCode c) {
  switch (c) {
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kOutOfRange:
      return 400;
    case absl::StatusCode::kUnauthenticated:
      return 401;
    case absl::StatusCode::kPermissionDenied:
      return 403;
    case absl::StatusCode::kNotFound:
      return 404;
    case absl::StatusCode::kFailedPrecondition:
    case absl::StatusCode::kAlreadyExists:
      return 409;
    case absl::StatusCode::kResourceExhausted:
      return 429;
    case absl::StatusCode::kUnavailable:
      return 503;
    default:
      return 500;
  }
}

void SendError(const absl::Status& st, httplib::Response& res) {
  res.status = HttpCode(st.code());
  nlohmann::json j{{"error", std::string(st.message())},
                   {"code", absl::StatusCodeToString(st.code())}};
  res.set_content(j.dump() + "\n", "application/json");
}

void SendJson(const google::protobuf::Message& m, httplib::Response& res) {
  res.set_header("Cache-Control", "no-store");
  res.set_content(ToJson(m) + "\n", "application/json");
}

const char* ContentType(const std::string& name) {
  const std::string ext = fs::path(name).extension().string();
  if (ext == ".json" || ext == ".gltf")
    return ext == ".gltf" ? "model/gltf+json" : "application/json";
  if (ext == ".png") return "image/png";
  if (ext == ".exr") return "image/x-exr";
  return "application/octet-stream";
}

// Streams a file (an output blob or a live file) in 64 KiB pieces.
void SendFile(const std::string& path, const std::string& name, httplib::Response& res) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  auto in = std::make_shared<std::ifstream>(path, std::ios::binary);
  if (ec || !*in) return SendError(absl::NotFoundError(absl::StrCat(name, ": not found")), res);
  res.set_header("Cache-Control", "no-cache");
  res.set_content_provider(static_cast<size_t>(size), ContentType(name),
                           [in](size_t offset, size_t length, httplib::DataSink& sink) {
                             std::string buf(std::min<size_t>(length, 64 * 1024), '\0');
                             in->seekg(static_cast<std::streamoff>(offset));
                             in->read(buf.data(), static_cast<std::streamsize>(buf.size()));
                             const auto got = in->gcount();
                             if (got <= 0) return false;
                             sink.write(buf.data(), static_cast<size_t>(got));
                             return true;
                           });
}

}  // namespace

void WebServer::ApiRoutes() {
  RenderService* svc = service_;
  http_->Get("/api/v1/jobs", [svc](const httplib::Request&, httplib::Response& res) {
    auto jobs = svc->ListJobs({});
    if (!jobs.ok()) return SendError(jobs.status(), res);
    pb::ListJobsResponse r;
    for (pb::Job& j : *jobs) *r.add_jobs() = std::move(j);
    SendJson(r, res);
  });
  http_->Get("/api/v1/workers", [svc](const httplib::Request&, httplib::Response& res) {
    pb::ListWorkersResponse r;
    for (pb::WorkerInfo& w : svc->Workers()) *r.add_workers() = std::move(w);
    SendJson(r, res);
  });
  http_->Get(R"(/api/v1/jobs/([^/]+))", [svc](const httplib::Request& req, httplib::Response& res) {
    auto j = svc->GetJob(req.matches[1]);
    if (!j.ok()) return SendError(j.status(), res);
    SendJson(*j, res);
  });
  http_->Get(R"(/api/v1/jobs/([^/]+)/spec)",
             [svc](const httplib::Request& req, httplib::Response& res) {
               auto r = svc->Request(req.matches[1]);
               if (!r.ok()) return SendError(r.status(), res);
               SendJson(r->spec(), res);
             });
  http_->Post(R"(/api/v1/jobs/([^/]+)/cancel)",
              [svc](const httplib::Request& req, httplib::Response& res) {
                auto j = svc->Cancel(req.matches[1]);
                if (!j.ok()) return SendError(j.status(), res);
                spdlog::info("event=http_cancel job={} remote={}", j->id(), req.remote_addr);
                SendJson(*j, res);
              });
  http_->Get(R"(/api/v1/jobs/([^/]+)/files/(.+))", [svc](const httplib::Request& req,
                                                         httplib::Response& res) {
    const std::string id = req.matches[1], name = req.matches[2];
    auto j = svc->GetJob(id);
    if (!j.ok()) return SendError(j.status(), res);
    // The scene file name rule: it can only name a file inside the directory it is joined to.
    if (auto st = ValidateSceneFileName(name, "files/"); !st.ok()) return SendError(st, res);
    if (absl::StartsWith(name, "live/"))  // each pass's files (bake_stage.cc)
      return SendFile((fs::path(svc->JobDir(id)) / name).string(), name, res);
    for (const pb::OutputFile& f : j->outputs())
      if (f.name() == name) {
        auto path = svc->blobs()->PathOf(FromProto(f.digest()));
        if (!path.ok()) return SendError(path.status(), res);
        return SendFile(*path, name, res);
      }
    SendError(
        absl::NotFoundError(absl::StrCat(id, " has no output ", name,
                                         j->state() == pb::JOB_STATE_SUCCEEDED ? "" : " (yet)")),
        res);
  });
  // The WatchJob feed as Server-Sent Events: the job at once, then at each change (at most
  // ~10 a second), `event: end` when it is final. A comment line every 15 s keeps proxies open
  // and finds clients that left.
  http_->Get(R"(/api/v1/jobs/([^/]+)/events)", [this, svc](const httplib::Request& req,
                                                           httplib::Response& res) {
    const std::string id = req.matches[1];
    if (auto j = svc->GetJob(id); !j.ok()) return SendError(j.status(), res);
    res.set_header("Cache-Control", "no-store");
    res.set_header("X-Accel-Buffering", "no");
    // One call streams the whole feed (RenderService::WatchJob), then ends the response.
    res.set_chunked_content_provider(
        "text/event-stream", [this, svc, id](size_t, httplib::DataSink& sink) {
          auto write = [&](const std::string& s) { return sink.write(s.data(), s.size()); };
          auto quiet_since = std::chrono::steady_clock::now();
          const absl::Status st = svc->WatchJob(
              id,
              [&](const pb::Job& j) {
                quiet_since = std::chrono::steady_clock::now();
                return write(absl::StrCat("data: ", ToJson(j), "\n\n"));
              },
              [&] {
                if (stopping_ || !sink.is_writable()) return true;
                if (std::chrono::steady_clock::now() - quiet_since < std::chrono::seconds(15))
                  return false;
                quiet_since = std::chrono::steady_clock::now();
                return !write(": keep-alive\n\n");
              });
          if (st.code() == absl::StatusCode::kCancelled) return false;  // the client or server left
          if (st.ok()) write("event: end\ndata: {}\n\n");
          sink.done();
          return true;
        });
  });
}

}  // namespace rad
