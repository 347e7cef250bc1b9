#include "rpc/blob_client.h"

#include <filesystem>
#include <fstream>
#include <set>

#include "absl/strings/str_cat.h"
#include "rpc/convert.h"
#include "rpc/grpc_status.h"

namespace rad {

namespace {
constexpr size_t kChunk = 1 << 20;  // upload chunk (the server accepts up to 4 MiB)
}  // namespace

absl::StatusOr<std::vector<BlobDigest>> UploadFiles(radiosity::v1::BlobService::StubInterface* stub,
                                                    const std::vector<std::string>& paths) {
  std::vector<BlobDigest> digests;
  radiosity::v1::FindMissingBlobsRequest find;
  for (const std::string& p : paths) {
    auto d = DigestOfFile(p);
    if (!d.ok()) return d.status();
    digests.push_back(*d);
    *find.add_digests() = ToProto(*d);
  }
  radiosity::v1::FindMissingBlobsResponse missing;
  {
    grpc::ClientContext ctx;
    if (auto st = FromGrpc(stub->FindMissingBlobs(&ctx, find, &missing)); !st.ok()) return st;
  }
  std::set<std::string> want;
  for (const auto& m : missing.missing()) want.insert(m.sha256());
  for (size_t i = 0; i < paths.size(); ++i) {
    if (!want.erase(digests[i].sha256)) continue;  // present, or already sent (duplicate file)
    grpc::ClientContext ctx;
    radiosity::v1::UploadBlobResponse resp;
    auto writer = stub->UploadBlob(&ctx, &resp);
    radiosity::v1::UploadBlobRequest msg;
    *msg.mutable_digest() = ToProto(digests[i]);
    bool ok = writer->Write(msg);
    std::ifstream f(paths[i], std::ios::binary);
    std::string buf(kChunk, '\0');
    while (ok && f) {
      f.read(buf.data(), static_cast<std::streamsize>(buf.size()));
      const std::streamsize n = f.gcount();
      if (n <= 0) break;
      msg.set_data(buf.data(), static_cast<size_t>(n));
      ok = writer->Write(msg);
    }
    writer->WritesDone();
    if (auto st = FromGrpc(writer->Finish()); !st.ok())
      return absl::Status(st.code(), absl::StrCat(paths[i], ": upload: ", st.message()));
  }
  return digests;
}

absl::Status DownloadToFile(radiosity::v1::BlobService::StubInterface* stub, const BlobDigest& d,
                            const std::string& path) {
  const std::string temp = path + ".part";
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out) return absl::PermissionDeniedError(absl::StrCat(temp, ": cannot write"));
    grpc::ClientContext ctx;
    radiosity::v1::DownloadBlobRequest req;
    *req.mutable_digest() = ToProto(d);
    auto reader = stub->DownloadBlob(&ctx, req);
    radiosity::v1::DownloadBlobResponse msg;
    while (reader->Read(&msg))
      out.write(msg.data().data(), static_cast<std::streamsize>(msg.data().size()));
    if (auto st = FromGrpc(reader->Finish()); !st.ok()) {
      std::filesystem::remove(temp);
      return st;
    }
    if (!out) return absl::InternalError(absl::StrCat(temp, ": write error"));
  }
  auto got = DigestOfFile(temp);
  if (!got.ok() || !(*got == d)) {
    std::filesystem::remove(temp);
    return absl::DataLossError(absl::StrCat(path, ": downloaded bytes do not match the digest"));
  }
  std::error_code ec;
  std::filesystem::rename(temp, path, ec);
  if (ec) return absl::InternalError(absl::StrCat(path, ": ", ec.message()));
  return absl::OkStatus();
}

absl::StatusOr<std::string> FetchIntoCache(radiosity::v1::BlobService::StubInterface* stub,
                                           BlobStore* cache, const BlobDigest& d) {
  if (!cache->Contains(d)) {
    auto w = cache->StartWrite(d);
    if (!w.ok()) return w.status();
    grpc::ClientContext ctx;
    radiosity::v1::DownloadBlobRequest req;
    *req.mutable_digest() = ToProto(d);
    auto reader = stub->DownloadBlob(&ctx, req);
    radiosity::v1::DownloadBlobResponse msg;
    absl::Status append = absl::OkStatus();
    while (reader->Read(&msg)) {
      if (append.ok()) append = (*w)->Append(msg.data().data(), msg.data().size());
      if (!append.ok()) ctx.TryCancel();
    }
    const absl::Status got = FromGrpc(reader->Finish());
    if (!append.ok()) return append;
    if (!got.ok()) return got;
    if (auto st = (*w)->Commit(); !st.ok())
      return absl::DataLossError(absl::StrCat("blob ", d.sha256, ": ", st.message()));
  }
  cache->Touch(d);
  return cache->PathOf(d);
}

}  // namespace rad
