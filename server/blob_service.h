// radiosity.v1.BlobService over the server's BlobStore (proto/radiosity/v1/blob.proto lists
// the error codes). The client side of the same service is rpc/blob_client.h.
#pragma once

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "cas/blob_store.h"
#include "radiosity/v1/blob.grpc.pb.h"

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

}  // namespace rad
