// radiosity.v1.BlobService over a BlobStore (proto/radiosity/v1/blob.proto lists the error
// codes), and the client-side helpers that upload what the server lacks and download blobs
// into files. Digest messages convert to core types here and nowhere else.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "radiosity/v1/blob.grpc.pb.h"
#include "server/blob_store.h"
#include "server/convert.h"

namespace rad {

class Authorizer;

class BlobServiceImpl final : public radiosity::v1::BlobService::Service {
 public:
  // `auth` (optional): every call needs a client or a worker token.
  explicit BlobServiceImpl(BlobStore* store, const Authorizer* auth = nullptr)
      : store_(store), auth_(auth) {}
  grpc::Status FindMissingBlobs(grpc::ServerContext*,
                                const radiosity::v1::FindMissingBlobsRequest* req,
                                radiosity::v1::FindMissingBlobsResponse* resp) override;
  grpc::Status UploadBlob(grpc::ServerContext*,
                          grpc::ServerReader<radiosity::v1::UploadBlobRequest>* reader,
                          radiosity::v1::UploadBlobResponse* resp) override;
  grpc::Status DownloadBlob(grpc::ServerContext*, const radiosity::v1::DownloadBlobRequest* req,
                            grpc::ServerWriter<radiosity::v1::DownloadBlobResponse>* w) override;

 private:
  BlobStore* store_;
  const Authorizer* auth_;
};

// Client side. Uploads every file whose blob the server lacks (one FindMissingBlobs call);
// returns their digests in order.
absl::StatusOr<std::vector<BlobDigest>> UploadFiles(radiosity::v1::BlobService::StubInterface* stub,
                                                    const std::vector<std::string>& paths);
// Downloads a blob into `path` (written to a temporary name, verified, then renamed).
absl::Status DownloadToFile(radiosity::v1::BlobService::StubInterface* stub, const BlobDigest& d,
                            const std::string& path);

// A worker's local cache: the path of blob `d` in `cache`, downloading it first when the
// cache lacks it (streamed into the cache's verified writer, so a broken download leaves
// nothing). Marks it recently used.
absl::StatusOr<std::string> FetchIntoCache(radiosity::v1::BlobService::StubInterface* stub,
                                           BlobStore* cache, const BlobDigest& d);

}  // namespace rad
