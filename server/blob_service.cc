#include "server/blob_service.h"

#include <filesystem>
#include <fstream>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/util/clock.h"
#include "rpc/auth.h"
#include "rpc/convert.h"
#include "rpc/grpc_status.h"
#include "server/stream_watchdog.h"

namespace rad {

namespace {
constexpr size_t kChunk = 1 << 20;
constexpr size_t kMaxUploadChunk = 4 << 20;
constexpr int kMaxFindDigests = 10000;
constexpr double kDay = 86400;

// The client a call comes from: its peer address without the port ("ipv4:10.0.0.7",
// "ipv6:[::1]", "unix:...").
std::string ClientOf(const grpc::ServerContext& ctx) {
  const std::string peer = ctx.peer();
  if (peer.rfind("unix:", 0) == 0) return peer;
  const size_t colon = peer.rfind(':');
  return colon == std::string::npos || colon < peer.find(':') + 1 ? peer : peer.substr(0, colon);
}

}  // namespace

absl::Status BlobServiceImpl::CheckQuota(const std::string& client, int64_t bytes) {
  std::lock_guard<std::mutex> lock(quota_mu_);
  auto& q = uploads_[client];
  const double now = UnixNow();
  while (!q.empty() && q.front().first < now - kDay) q.pop_front();
  int64_t used = 0;
  for (const auto& [t, b] : q) used += b;
  if (used + bytes <= options_.max_client_bytes_per_day) return absl::OkStatus();
  return absl::ResourceExhaustedError(absl::StrFormat(
      "client %s uploaded %.3f GiB in the last 24 h; %d bytes more would pass its quota of "
      "%.3f GiB (rad-server --max-client-upload-gb)",
      client, used / 1073741824.0, bytes, options_.max_client_bytes_per_day / 1073741824.0));
}

void BlobServiceImpl::Charge(const std::string& client, int64_t bytes) {
  std::lock_guard<std::mutex> lock(quota_mu_);
  uploads_[client].emplace_back(UnixNow(), bytes);
}

grpc::Status BlobServiceImpl::FindMissingBlobs(grpc::ServerContext* ctx,
                                               const radiosity::v1::FindMissingBlobsRequest* req,
                                               radiosity::v1::FindMissingBlobsResponse* resp) {
  if (auth_)
    if (grpc::Status a = auth_->Check(*ctx, Role::kAny); !a.ok()) return a;
  if (req->digests_size() > kMaxFindDigests)
    return grpc::Status(
        grpc::StatusCode::INVALID_ARGUMENT,
        absl::StrCat("digests: ", req->digests_size(), " is over ", kMaxFindDigests));
  std::set<std::pair<std::string, int64_t>> seen;
  for (int i = 0; i < req->digests_size(); ++i) {
    const BlobDigest d = FromProto(req->digests(i));
    if (auto st = ValidateDigest(d, absl::StrCat("digests[", i, "]")); !st.ok()) return ToGrpc(st);
    if (!seen.insert({d.sha256, d.size_bytes}).second) continue;
    if (!store_->Contains(d)) *resp->add_missing() = req->digests(i);
  }
  return grpc::Status::OK;
}

grpc::Status BlobServiceImpl::UploadBlob(
    grpc::ServerContext* ctx, grpc::ServerReader<radiosity::v1::UploadBlobRequest>* reader,
    radiosity::v1::UploadBlobResponse* resp) {
  if (auth_)
    if (grpc::Status a = auth_->Check(*ctx, Role::kAny); !a.ok()) return a;
  radiosity::v1::UploadBlobRequest msg;
  if (!reader->Read(&msg))
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "empty upload stream");
  if (!msg.has_digest())
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        "the first message of an upload must be the digest");
  const BlobDigest d = FromProto(msg.digest());
  if (auto st = ValidateDigest(d, "digest"); !st.ok()) return ToGrpc(st);
  *resp->mutable_digest() = msg.digest();
  if (store_->Contains(d)) {
    resp->set_already_present(true);
    return grpc::Status::OK;  // the client's remaining writes fail; its Finish() sees OK
  }
  const std::string client = ClientOf(*ctx);
  if (auto st = CheckQuota(client, d.size_bytes); !st.ok()) return ToGrpc(st);
  auto w = store_->StartWrite(d);
  if (!w.ok()) return ToGrpc(w.status());
  while (Timed(watchdog_, ctx, [&] { return reader->Read(&msg); })) {
    if (!msg.has_data())
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "a second digest in one upload");
    if (msg.data().size() > kMaxUploadChunk)
      return grpc::Status(
          grpc::StatusCode::INVALID_ARGUMENT,
          absl::StrCat("data: a message of ", msg.data().size(), " bytes is over 4 MiB"));
    if (auto st = (*w)->Append(msg.data().data(), msg.data().size()); !st.ok()) return ToGrpc(st);
  }
  if (ctx->IsCancelled())
    return grpc::Status(grpc::StatusCode::CANCELLED, "upload stalled or cancelled");
  if (auto st = (*w)->Commit(); !st.ok()) return ToGrpc(st);
  Charge(client, d.size_bytes);
  return grpc::Status::OK;
}

grpc::Status BlobServiceImpl::DownloadBlob(
    grpc::ServerContext* ctx, const radiosity::v1::DownloadBlobRequest* req,
    grpc::ServerWriter<radiosity::v1::DownloadBlobResponse>* writer) {
  if (auth_)
    if (grpc::Status a = auth_->Check(*ctx, Role::kAny); !a.ok()) return a;
  const BlobDigest d = FromProto(req->digest());
  if (auto st = ValidateDigest(d, "digest"); !st.ok()) return ToGrpc(st);
  if (req->offset() < 0 || req->offset() > d.size_bytes)
    return grpc::Status(
        grpc::StatusCode::INVALID_ARGUMENT,
        absl::StrCat("offset=", req->offset(), ": must be in [0, ", d.size_bytes, "]"));
  auto path = store_->PathOf(d);
  if (!path.ok()) return ToGrpc(path.status());
  std::ifstream f(*path, std::ios::binary);
  if (!f) return grpc::Status(grpc::StatusCode::INTERNAL, absl::StrCat(*path, ": cannot open"));
  f.seekg(req->offset());
  std::string buf(kChunk, '\0');
  radiosity::v1::DownloadBlobResponse msg;
  while (f && !ctx->IsCancelled()) {
    f.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize n = f.gcount();
    if (n <= 0) break;
    msg.set_data(buf.data(), static_cast<size_t>(n));
    if (!Timed(watchdog_, ctx, [&] { return writer->Write(msg); }))
      return grpc::Status(grpc::StatusCode::CANCELLED, "client went away or stalled");
  }
  if (ctx->IsCancelled()) return grpc::Status(grpc::StatusCode::CANCELLED, "cancelled");
  return grpc::Status::OK;
}

}  // namespace rad
