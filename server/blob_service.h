// radiosity.v1.BlobService over the server's BlobStore (proto/radiosity/v1/blob.proto lists
// the error codes). The client side of the same service is rpc/blob_client.h.
#pragma once

#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include <grpcpp/grpcpp.h>

#include "cas/blob_store.h"
#include "radiosity/v1/blob.grpc.pb.h"

namespace rad {

class Authorizer;
class StreamWatchdog;

struct BlobServiceOptions {
  // Bytes one client (its peer address, without the port) may upload in any 24 hours; an
  // upload over it is RESOURCE_EXHAUSTED before it starts. Counted in memory.
  int64_t max_client_bytes_per_day = 256ll << 30;
};

class BlobServiceImpl final : public radiosity::v1::BlobService::Service {
 public:
  using Options = BlobServiceOptions;
  // `auth` (optional): every call needs a client or a worker token. `watchdog` (optional):
  // cancels uploads and downloads whose peer stalls.
  explicit BlobServiceImpl(BlobStore* store, const Authorizer* auth = nullptr, Options options = {},
                           StreamWatchdog* watchdog = nullptr)
      : store_(store), auth_(auth), options_(options), watchdog_(watchdog) {}
  grpc::Status FindMissingBlobs(grpc::ServerContext*,
                                const radiosity::v1::FindMissingBlobsRequest* req,
                                radiosity::v1::FindMissingBlobsResponse* resp) override;
  grpc::Status UploadBlob(grpc::ServerContext*,
                          grpc::ServerReader<radiosity::v1::UploadBlobRequest>* reader,
                          radiosity::v1::UploadBlobResponse* resp) override;
  grpc::Status DownloadBlob(grpc::ServerContext*, const radiosity::v1::DownloadBlobRequest* req,
                            grpc::ServerWriter<radiosity::v1::DownloadBlobResponse>* w) override;

 private:
  // OK, or RESOURCE_EXHAUSTED when `client` would pass its daily upload quota with `bytes`.
  absl::Status CheckQuota(const std::string& client, int64_t bytes);
  void Charge(const std::string& client, int64_t bytes);

  BlobStore* store_;
  const Authorizer* auth_;
  Options options_;
  StreamWatchdog* watchdog_;
  std::mutex quota_mu_;
  std::map<std::string, std::deque<std::pair<double, int64_t>>>
      uploads_;  // client -> (time, bytes)
};

}  // namespace rad
