#include "server/blob_service.h"

#include <filesystem>
#include <fstream>
#include <set>

#include "absl/strings/str_cat.h"
#include "rpc/auth.h"
#include "rpc/convert.h"
#include "rpc/grpc_status.h"

namespace rad {

namespace {
constexpr size_t kChunk = 1 << 20;
constexpr size_t kMaxUploadChunk = 4 << 20;
constexpr int kMaxFindDigests = 10000;
}  // namespace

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
  auto w = store_->StartWrite(d);
  if (!w.ok()) return ToGrpc(w.status());
  while (reader->Read(&msg)) {
    if (!msg.has_data())
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "a second digest in one upload");
    if (msg.data().size() > kMaxUploadChunk)
      return grpc::Status(
          grpc::StatusCode::INVALID_ARGUMENT,
          absl::StrCat("data: a message of ", msg.data().size(), " bytes is over 4 MiB"));
    if (auto st = (*w)->Append(msg.data().data(), msg.data().size()); !st.ok()) return ToGrpc(st);
  }
  if (auto st = (*w)->Commit(); !st.ok()) return ToGrpc(st);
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
    if (!writer->Write(msg)) return grpc::Status(grpc::StatusCode::CANCELLED, "client went away");
  }
  if (ctx->IsCancelled()) return grpc::Status(grpc::StatusCode::CANCELLED, "cancelled");
  return grpc::Status::OK;
}

}  // namespace rad
