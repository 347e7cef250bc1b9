#include "worker/bake/bake_task.h"

#include <filesystem>
#include <fstream>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "core/bake/bake_pipeline.h"
#include "core/bake/transport.h"
#include "core/util/file_util.h"
#include "rpc/convert.h"
#include "rpc/task_codec.h"

namespace rad {
namespace fs = std::filesystem;
namespace pb = radiosity::v1;

namespace {

absl::StatusOr<std::string> ReadBlob(const BlobFetcher& fetch, const BlobDigest& d) {
  auto path = fetch(d);
  if (!path.ok()) return path.status();
  return ReadFileBytes(*path);
}

}  // namespace

absl::Status BakeTaskHandler::LoadContext(const pb::Task& task, const BlobFetcher& fetch) {
  const pb::GatherTask& g = task.gather();
  auto bytes = ReadBlob(fetch, FromProto(g.context()));
  if (!bytes.ok()) return bytes.status();
  pb::BakeContext bc;
  if (!bc.ParseFromString(*bytes)) return absl::DataLossError("bake context does not parse");
  const std::string dir = (fs::path(work_dir_) / g.context().sha256()).string();
  if (auto st = MaterializeFiles(bc.files(), fetch, dir); !st.ok()) return st;
  auto c = std::make_unique<Context>();
  SceneLimits limits;
  limits.confine_to_directory = true;
  auto bake = PrepareBake((fs::path(dir) / bc.scene()).string(), bc.spec(), limits);
  if (!bake.ok()) return bake.status();
  c->bake = *std::move(bake);
  c->job_id = task.job_id();
  const BakeSettings& bs = c->bake.settings.bake;
  if (bs.transport_memory_mb > 0) c->transport_key = TransportKey(c->bake.scene, c->bake.atlas, bs);
  // Relight: the held gatherer's rows serve the new context too.
  if (ctx_ && !c->transport_key.empty() && ctx_->transport_key == c->transport_key &&
      ctx_->gatherer->stats().transport) {
    if (auto st = ctx_->gatherer->Relight(c->bake.scene); st.ok()) {
      c->gatherer = std::move(ctx_->gatherer);
      c->reused_from = ctx_->job_id;
      spdlog::info("event=transport_reused job={} from={} rows={}", task.job_id(), ctx_->job_id,
                   c->gatherer->stats().rows_kept);
    } else {
      spdlog::warn("event=relight_refused job={} from={} error=\"{}\"", task.job_id(), ctx_->job_id,
                   std::string(st.message()));
    }
  }
  // The old gatherer's GL objects go before the new one's are made.
  ctx_.reset();
  context_sha_.clear();
  if (!c->gatherer) {
    auto gatherer =
        GlGatherer::Create(c->bake.scene, c->bake.atlas, GlGathererOptions::ForBake(bs));
    if (!gatherer.ok()) return gatherer.status();
    c->gatherer = *std::move(gatherer);
  }
  spdlog::info("event=bake_context job={} scene={} triangles={} texels={}", task.job_id(),
               bc.scene(), c->bake.scene.TriangleCount(), c->bake.atlas.texels.size());
  ctx_ = std::move(c);
  context_sha_ = g.context().sha256();
  return absl::OkStatus();
}

absl::StatusOr<std::string> BakeTaskHandler::Run(const pb::Task& task, const BlobFetcher& fetch) {
  if (task.payload_case() != pb::Task::kGather)
    return absl::InvalidArgumentError(
        absl::StrCat("task ", task.job_id(), "/", task.task_id(), " is not a gather task"));
  const pb::GatherTask& g = task.gather();
  if (!ctx_ || context_sha_ != g.context().sha256())
    if (auto st = LoadContext(task, fetch); !st.ok()) return st;
  if (ctx_->lightmap_sha != g.lightmap().sha256()) {
    auto bytes = ReadBlob(fetch, FromProto(g.lightmap()));
    if (!bytes.ok()) return bytes.status();
    auto lm = UnpackLightmap(*bytes);
    if (!lm.ok()) return lm.status();
    if (auto st = ctx_->gatherer->SetLightmap(*lm); !st.ok()) return st;
    ctx_->lightmap_sha = g.lightmap().sha256();
  }
  auto points = UnpackPoints(g.points());
  if (!points.ok()) return points.status();
  const GlGathererStats before = ctx_->gatherer->stats();
  std::vector<GatherValue> values;
  if (auto st = ctx_->gatherer->Gather(*points, &values); !st.ok()) return st;
  const GlGathererStats& after = ctx_->gatherer->stats();
  pb::GatherResult r;
  r.set_values(PackValues(values));
  r.set_chunks_drawn(after.chunks_drawn - before.chunks_drawn);
  r.set_chunks_culled(after.chunks_culled - before.chunks_culled);
  r.set_chunks_coarse(after.chunks_coarse - before.chunks_coarse);
  r.set_triangles_drawn(after.triangles_drawn - before.triangles_drawn);
  r.set_triangles_hidden(after.triangles_hidden - before.triangles_hidden);
  r.set_triangles_no_pixel(after.triangles_no_pixel - before.triangles_no_pixel);
  r.set_hemicubes_rendered(after.hemicubes - before.hemicubes);
  r.set_transport_used(after.transport);
  r.set_rows_kept(after.rows_kept - before.rows_kept);
  r.set_rows_not_kept(after.rows_not_kept - before.rows_not_kept);
  r.set_rows_applied(after.rows_applied - before.rows_applied);
  r.set_transport_bytes(after.transport_bytes - before.transport_bytes);
  r.set_transport_entries(after.transport_entries - before.transport_entries);
  r.set_capture_seconds(after.capture_seconds - before.capture_seconds);
  r.set_capture_gl_seconds(after.capture_gl_seconds - before.capture_gl_seconds);
  r.set_capture_row_seconds(after.capture_row_seconds - before.capture_row_seconds);
  r.set_transport_reused_from(ctx_->reused_from);
  return r.SerializeAsString();
}

}  // namespace rad
