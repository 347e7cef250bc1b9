#include "client/client.h"

#include <chrono>
#include <filesystem>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/scene/scene_files.h"
#include "radiosity/v1/blob.grpc.pb.h"
#include "rpc/blob_client.h"
#include "rpc/convert.h"
#include "rpc/grpc_status.h"

namespace rad {
namespace fs = std::filesystem;
namespace pb = radiosity::v1;

const char* StateName(pb::JobState s) {
  switch (s) {
    case pb::JOB_STATE_QUEUED:
      return "queued";
    case pb::JOB_STATE_RUNNING:
      return "running";
    case pb::JOB_STATE_SUCCEEDED:
      return "succeeded";
    case pb::JOB_STATE_FAILED:
      return "failed";
    case pb::JOB_STATE_CANCELLED:
      return "cancelled";
    default:
      return "unknown";
  }
}

std::string ProgressLine(const pb::Job& j) {
  const pb::Progress& p = j.progress();
  std::string s = absl::StrCat(j.id(), " ", StateName(j.state()), " ", p.stage());
  if (p.stage() == "bake") {
    absl::StrAppend(&s, " pass ", p.pass(), "/", p.max_passes());
    if (p.texels_total() > 0)
      absl::StrAppend(&s, " texels ", p.texels_done(), "/", p.texels_total());
    if (p.passes_done() > 0)
      absl::StrAppend(
          &s, absl::StrFormat(" residual %.2e est_error %.2e", p.residual(), p.estimated_error()));
  } else if (p.stage() == "trace") {
    absl::StrAppend(&s, " tiles ", p.tiles_done(), "/", p.tiles_total());
  }
  if (p.workers() > 0) absl::StrAppend(&s, " workers ", p.workers());
  if (p.eta_seconds() > 0) absl::StrAppend(&s, absl::StrFormat(" eta %.0fs", p.eta_seconds()));
  if (j.bake_cached()) absl::StrAppend(&s, " (bake cached)");
  if (!j.error().empty()) absl::StrAppend(&s, ": ", j.error());
  return s;
}

RadClient::RadClient(std::shared_ptr<grpc::Channel> channel)
    : channel_(std::move(channel)), jobs_(pb::JobService::NewStub(channel_)) {}

absl::StatusOr<pb::Job> RadClient::Submit(const std::string& scene_path, const pb::JobSpec& spec,
                                          int priority) {
  auto files = SceneFiles(scene_path);
  if (!files.ok()) return files.status();
  // The sky's map travels with the scene (named relative to the scene's directory).
  if (const std::string& map = spec.environment().map(); !map.empty()) {
    if (auto st = ValidateSceneFileName(map, "environment.map"); !st.ok()) return st;
    const std::string path = (std::filesystem::path(scene_path).parent_path() / map).string();
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
      return absl::NotFoundError(absl::StrCat("environment.map '", map, "': no such file ", path));
    bool listed = false;
    for (const SceneFileRef& f : *files) listed |= f.name == map;
    if (!listed) files->push_back({map, path});
  }
  std::vector<std::string> paths;
  for (const SceneFileRef& f : *files) paths.push_back(f.path);
  auto blob_stub = pb::BlobService::NewStub(channel_);
  auto digests = UploadFiles(blob_stub.get(), paths);
  if (!digests.ok()) return digests.status();
  pb::SubmitJobRequest req;
  for (size_t i = 0; i < files->size(); ++i) {
    pb::SceneFile* f = req.add_files();
    f->set_name((*files)[i].name);
    *f->mutable_digest() = ToProto((*digests)[i]);
  }
  req.set_scene((*files)[0].name);
  *req.mutable_spec() = spec;
  req.set_priority(priority);
  grpc::ClientContext ctx;
  pb::Job job;
  if (auto st = FromGrpc(jobs_->SubmitJob(&ctx, req, &job)); !st.ok()) return st;
  return job;
}

absl::StatusOr<pb::Job> RadClient::Get(const std::string& job_id) {
  grpc::ClientContext ctx;
  pb::GetJobRequest req;
  req.set_job_id(job_id);
  pb::Job job;
  if (auto st = FromGrpc(jobs_->GetJob(&ctx, req, &job)); !st.ok()) return st;
  return job;
}

absl::StatusOr<pb::Job> RadClient::Watch(const std::string& job_id,
                                         const std::function<void(const pb::Job&)>& on_event,
                                         double rejoin_seconds) {
  auto unavailable_since = std::chrono::steady_clock::now();
  bool unavailable = false;
  double backoff = 0.2;
  pb::Job last;
  while (true) {
    grpc::ClientContext ctx;
    pb::WatchJobRequest req;
    req.set_job_id(job_id);
    auto reader = jobs_->WatchJob(&ctx, req);
    pb::JobEvent ev;
    bool got = false;
    while (reader->Read(&ev)) {
      got = true;
      unavailable = false;
      backoff = 0.2;
      last = ev.job();
      if (on_event) on_event(last);
    }
    const grpc::Status st = reader->Finish();
    if (got && IsTerminal(last.state())) return last;
    if (st.ok() && !got) return absl::InternalError("the watch stream ended without an event");
    if (!st.ok() && st.error_code() != grpc::StatusCode::UNAVAILABLE &&
        st.error_code() != grpc::StatusCode::CANCELLED)
      return FromGrpc(st);
    // The server went away (or restarts): rejoin.
    if (!unavailable) {
      unavailable = true;
      unavailable_since = std::chrono::steady_clock::now();
    }
    const double waited =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - unavailable_since).count();
    if (waited > rejoin_seconds)
      return absl::UnavailableError(
          absl::StrCat("server unreachable for ", waited, " s: ", st.error_message()));
    std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(backoff * 1000)));
    backoff = std::min(backoff * 2, 5.0);
  }
}

absl::Status RadClient::Fetch(const std::string& job_id, const std::string& out_dir) {
  auto job = Get(job_id);
  if (!job.ok()) return job.status();
  if (job->state() != pb::JOB_STATE_SUCCEEDED)
    return absl::FailedPreconditionError(absl::StrCat(
        "job ", job_id, " is ", StateName(job->state()), ": only a succeeded job has outputs"));
  auto blob_stub = pb::BlobService::NewStub(channel_);
  for (const pb::OutputFile& o : job->outputs()) {
    if (auto st = ValidateSceneFileName(o.name(), "output name"); !st.ok()) return st;
    const fs::path dest = fs::path(out_dir) / o.name();
    std::error_code ec;
    fs::create_directories(dest.parent_path(), ec);
    if (ec)
      return absl::PermissionDeniedError(
          absl::StrCat(dest.parent_path().string(), ": ", ec.message()));
    if (auto st = DownloadToFile(blob_stub.get(), FromProto(o.digest()), dest.string()); !st.ok())
      return absl::Status(st.code(), absl::StrCat(o.name(), ": ", st.message()));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<pb::Job>> RadClient::List() {
  grpc::ClientContext ctx;
  pb::ListJobsRequest req;
  pb::ListJobsResponse resp;
  if (auto st = FromGrpc(jobs_->ListJobs(&ctx, req, &resp)); !st.ok()) return st;
  return std::vector<pb::Job>(resp.jobs().begin(), resp.jobs().end());
}

absl::StatusOr<pb::Job> RadClient::Cancel(const std::string& job_id) {
  grpc::ClientContext ctx;
  pb::CancelJobRequest req;
  req.set_job_id(job_id);
  pb::Job job;
  if (auto st = FromGrpc(jobs_->CancelJob(&ctx, req, &job)); !st.ok()) return st;
  return job;
}

absl::StatusOr<std::vector<pb::WorkerInfo>> RadClient::Workers() {
  grpc::ClientContext ctx;
  pb::ListWorkersRequest req;
  pb::ListWorkersResponse resp;
  if (auto st = FromGrpc(jobs_->ListWorkers(&ctx, req, &resp)); !st.ok()) return st;
  return std::vector<pb::WorkerInfo>(resp.workers().begin(), resp.workers().end());
}

}  // namespace rad
