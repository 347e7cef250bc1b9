#include "worker/trace/trace_task.h"

#include <chrono>
#include <filesystem>
#include <fstream>

#include <google/protobuf/util/json_util.h>
#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "core/util/file_util.h"
#include "rpc/convert.h"
#include "rpc/task_codec.h"

namespace rad {
namespace fs = std::filesystem;
namespace pb = radiosity::v1;

absl::StatusOr<std::shared_ptr<const LoadedBake>> TraceTaskHandler::Load(const pb::Digest& context,
                                                                         const BlobFetcher& fetch) {
  std::lock_guard<std::mutex> lock(mu_);
  if (bake_ && context_sha_ == context.sha256()) return bake_;
  bake_.reset();
  auto path = fetch(FromProto(context));
  if (!path.ok()) return path.status();
  auto bytes = ReadFileBytes(*path);
  if (!bytes.ok()) return bytes.status();
  pb::TraceContext tc;
  if (!tc.ParseFromString(*bytes)) return absl::DataLossError("trace context does not parse");
  const std::string dir = (fs::path(work_dir_) / context.sha256()).string();
  if (auto st = MaterializeFiles(tc.files(), fetch, dir); !st.ok()) return st;
  std::string json;
  google::protobuf::util::JsonPrintOptions jo;
  jo.preserve_proto_field_names = true;
  if (!google::protobuf::util::MessageToJsonString(tc.spec(), &json, jo).ok())
    return absl::InternalError("cannot write the spec as JSON");
  const std::string spec_path = (fs::path(dir) / "spec.json").string();
  if (auto st = WriteFileBytes(spec_path, json); !st.ok()) return st;
  auto loaded = LoadBake(dir, spec_path, build_threads_);
  if (!loaded.ok()) return loaded.status();
  spdlog::info("event=trace_context context={} triangles={} load_seconds={:.2f}",
               context.sha256().substr(0, 12), loaded->tracer->scene().TriangleCount(),
               loaded->load_seconds);
  bake_ = std::make_shared<const LoadedBake>(*std::move(loaded));
  context_sha_ = context.sha256();
  return bake_;
}

absl::StatusOr<std::string> TraceTaskHandler::Run(const pb::Task& task, const BlobFetcher& fetch) {
  if (task.payload_case() != pb::Task::kTraceTile)
    return absl::InvalidArgumentError(
        absl::StrCat("task ", task.job_id(), "/", task.task_id(), " is not a trace_tile task"));
  const pb::TraceTileTask& t = task.trace_tile();
  auto bake = Load(t.context(), fetch);
  if (!bake.ok()) return bake.status();
  const Tracer& tracer = *(*bake)->tracer;
  const ImageSettings& img = tracer.settings().image;
  if (t.x0() < 0 || t.y0() < 0 || t.width() < 1 || t.height() < 1 ||
      t.x0() + t.width() > img.width || t.y0() + t.height() > img.height)
    return absl::InvalidArgumentError(absl::StrCat("tile ", t.x0(), ",", t.y0(), " ", t.width(),
                                                   "x", t.height(), " is outside the ", img.width,
                                                   "x", img.height, " image"));
  const auto t0 = std::chrono::steady_clock::now();
  const TileResult r = tracer.RenderTile(TileRect{t.x0(), t.y0(), t.width(), t.height()});
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return ToProto(r, s).SerializeAsString();
}

}  // namespace rad
