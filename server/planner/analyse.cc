#include "server/planner/analyse.h"

#include <algorithm>
#include <filesystem>
#include <set>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "core/scene/scene_files.h"
#include "core/util/build_info.h"
#include "rpc/convert.h"
#include "server/planner/planner_state.h"
#include "server/planner/stage.h"

namespace rad {
namespace fs = std::filesystem;
namespace pb = radiosity::v1;

absl::Status ValidateSubmission(const pb::SubmitJobRequest& req, const SubmitLimits& limits) {
  if (req.files_size() < 1 || req.files_size() > 10000)
    return absl::InvalidArgumentError(
        absl::StrCat("files: ", req.files_size(), " files; 1 to 10000 are allowed"));
  if (req.priority() < -1000 || req.priority() > 1000)
    return absl::InvalidArgumentError(
        absl::StrCat("priority: ", req.priority(), " is outside [-1000, 1000]"));
  std::set<std::string> names;
  int64_t bytes = 0;
  for (int i = 0; i < req.files_size(); ++i) {
    const std::string field = absl::StrCat("files[", i, "].name");
    if (auto st = ValidateSceneFileName(req.files(i).name(), field); !st.ok()) return st;
    if (!names.insert(req.files(i).name()).second)
      return absl::InvalidArgumentError(
          absl::StrCat(field, " '", req.files(i).name(), "' appears twice"));
    const BlobDigest d = FromProto(req.files(i).digest());
    if (auto st = ValidateDigest(d, absl::StrCat("files[", i, "].digest")); !st.ok()) return st;
    bytes += d.size_bytes;
  }
  if (!names.count(req.scene()))
    return absl::InvalidArgumentError(
        absl::StrCat("scene: '", req.scene(), "' is not one of the files"));
  if (bytes > limits.max_job_input_bytes)
    return absl::ResourceExhaustedError(absl::StrCat("the scene's files hold ", bytes,
                                                     " bytes; this server accepts at most ",
                                                     limits.max_job_input_bytes));
  return absl::OkStatus();
}

absl::StatusOr<std::string> MaterializeInputs(const BlobStore& blobs,
                                              const pb::SubmitJobRequest& req,
                                              const std::string& dir) {
  for (int i = 0; i < req.files_size(); ++i) {
    const pb::SceneFile& f = req.files(i);
    auto src = blobs.PathOf(FromProto(f.digest()));
    if (!src.ok())
      return absl::FailedPreconditionError(
          absl::StrCat("files[", i, "] '", f.name(), "': blob ", f.digest().sha256(),
                       " is not on the server (upload it with BlobService.UploadBlob first)"));
    const fs::path dest = fs::path(dir) / f.name();  // the name passed ValidateSceneFileName
    std::error_code ec;
    fs::create_directories(dest.parent_path(), ec);
    fs::create_hard_link(*src, dest, ec);
    if (ec) {
      ec.clear();
      fs::copy_file(*src, dest, fs::copy_options::overwrite_existing, ec);
    }
    if (ec) return absl::InternalError(absl::StrCat(dest.string(), ": ", ec.message()));
  }
  return (fs::path(dir) / req.scene()).string();
}

std::string BakeKey(const pb::SubmitJobRequest& req, const JobSettings& settings) {
  std::vector<std::pair<std::string, BlobDigest>> files;
  for (const pb::SceneFile& f : req.files()) files.push_back({f.name(), FromProto(f.digest())});
  std::sort(files.begin(), files.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  nlohmann::json list = nlohmann::json::array();
  for (const auto& [name, d] : files) list.push_back({name, d.sha256, d.size_bytes});
  const nlohmann::json all = SettingsToJson(settings);
  const std::string key_text =
      absl::StrCat(RAD_VERSION, "\n", GitCommit(), "\n", req.scene(), "\n", list.dump(), "\n",
                   all["bake"].dump(), "\n", all.value("probes", nlohmann::json::array()).dump(),
                   "\n", all.value("environment", nlohmann::json::object()).dump());
  Sha256 h;
  h.Update(key_text.data(), key_text.size());
  return h.HexDigest();
}

absl::Status WithoutInputDir(const absl::Status& st, const std::string& input_dir) {
  if (st.ok()) return st;
  return absl::Status(st.code(), absl::StrReplaceAll(st.message(), {{input_dir + "/", ""}}));
}

absl::Status AnalyseJob(const StageEnv& env, JobPlan* plan) {
  const std::string input_dir = (fs::path(plan->dir) / "input").string();
  std::error_code ec;
  if (!fs::exists(fs::path(input_dir) / plan->req.scene(), ec)) {
    auto m = MaterializeInputs(*env.blobs, plan->req, input_dir);
    if (!m.ok()) return m.status();
  }
  env.Progress(plan->job_id, [](pb::Progress* p) { p->set_stage("analyse"); });
  auto inputs = LoadBakeInputs((fs::path(input_dir) / plan->req.scene()).string(), plan->req.spec(),
                               env.limits);
  if (!inputs.ok()) return WithoutInputDir(inputs.status(), input_dir);
  plan->bake = *std::move(inputs);

  const Scene& scene = plan->bake.scene;
  if (!scene.HasLightSources())
    plan->skipped.push_back("no emitters or lights: no gathering, lightmaps are zero");
  for (const Material& m : scene.materials) plan->specular |= m.Specular() && !m.Emissive();
  if (!plan->specular)
    plan->skipped.push_back("no glossy or specular material: no reflection rays");
  if (plan->req.spec().bake_only()) plan->skipped.push_back("bake_only: no image stage");
  return absl::OkStatus();
}

}  // namespace rad
