// The client side of radiosity.v1.BlobService: upload what the server lacks, download blobs
// into files or into a worker's local cache. Used by the client and the workers.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "cas/blob_store.h"
#include "radiosity/v1/blob.grpc.pb.h"

namespace rad {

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
