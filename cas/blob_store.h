// The server's content-addressed blob store: one file per blob, named by its SHA-256, under
// DIR/blobs/<first two hex digits>/<digest>. A blob becomes visible only complete and
// verified: writers stream into a private temporary file, the length and SHA-256 are checked,
// then the file is renamed into place (atomic on POSIX), so a crash never leaves a partial
// blob under a digest name. Temporary files left by a crash are removed at Open.
// No gRPC here (server/blob_service.cc serves it). Thread-safe.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/util/sha256.h"

namespace rad {

struct BlobDigest {
  std::string sha256;  // 64 lowercase hex characters
  int64_t size_bytes = 0;
  bool operator==(const BlobDigest& o) const {
    return sha256 == o.sha256 && size_bytes == o.size_bytes;
  }
};

// INVALID_ARGUMENT naming `field` unless the digest is well formed.
absl::Status ValidateDigest(const BlobDigest& d, const std::string& field);
// The digest of a byte string / of a file's contents.
BlobDigest DigestOf(const std::string& bytes);
absl::StatusOr<BlobDigest> DigestOfFile(const std::string& path);

class BlobStore {
 public:
  struct Options {
    int64_t max_blob_bytes = 8ll << 30;  // uploads beyond this are RESOURCE_EXHAUSTED
    // A write that would leave less than this free on the store's filesystem (counting the
    // writes in progress) is RESOURCE_EXHAUSTED before it starts; 0: only ENOSPC stops it.
    int64_t min_free_bytes = 0;
  };
  static absl::StatusOr<std::unique_ptr<BlobStore>> Open(const std::string& dir, Options options);
  static absl::StatusOr<std::unique_ptr<BlobStore>> Open(const std::string& dir) {
    return Open(dir, Options{});
  }

  bool Contains(const BlobDigest& d) const;
  // The file holding a stored blob (for streaming it out); NOT_FOUND if absent.
  absl::StatusOr<std::string> PathOf(const BlobDigest& d) const;

  // One upload: Append the bytes in order, then Commit (verifies, makes visible) or drop the
  // writer (discards). Commit of a blob already present is OK and keeps the existing file.
  class Writer {
   public:
    ~Writer();
    absl::Status Append(const void* data, size_t n);
    absl::Status Commit();
    const BlobDigest& digest() const { return digest_; }

   private:
    friend class BlobStore;
    Writer() = default;
    BlobStore* store_ = nullptr;
    BlobDigest digest_;
    std::string temp_path_;
    int fd_ = -1;
    int64_t written_ = 0;
    int64_t reserved_ = 0;  // counted in BlobStore::reserved_ until committed or dropped
    Sha256 hash_;
    bool done_ = false;
  };
  // INVALID_ARGUMENT for a bad digest; RESOURCE_EXHAUSTED over max_blob_bytes or when the
  // disk would keep less than min_free_bytes.
  absl::StatusOr<std::unique_ptr<Writer>> StartWrite(const BlobDigest& d);
  // OK, or RESOURCE_EXHAUSTED when writing `bytes` more would leave less than min_free_bytes
  // on the store's filesystem (uploads in progress count as written). Names the figures.
  absl::Status CheckFreeSpace(int64_t bytes) const;

  // Stores bytes held in memory (tests, small blobs). Put and PutFile of a blob already stored
  // refresh its time (Touch), so retention counts its age from its last use.
  absl::StatusOr<BlobDigest> Put(const std::string& bytes);
  // Stores a file's contents (streamed; verified like an upload).
  absl::StatusOr<BlobDigest> PutFile(const std::string& path);
  // Every stored blob with its last use (modification time, seconds since the Unix epoch).
  struct Entry {
    BlobDigest digest;
    double mtime_unix = 0;
  };
  std::vector<Entry> List() const;
  // Removes a blob (retention); OK if absent.
  absl::Status Remove(const BlobDigest& d);
  // Total bytes of stored blobs.
  int64_t TotalBytes() const;
  // A cache's eviction: removes the least recently used blobs (by modification time, which
  // Touch() renews) until at most max_bytes remain; `keep` are never removed. Returns how
  // many were removed.
  int EvictToBudget(int64_t max_bytes, const std::vector<BlobDigest>& keep = {});
  void Touch(const BlobDigest& d);

  const std::string& dir() const { return dir_; }

 private:
  BlobStore(std::string dir, Options o) : dir_(std::move(dir)), options_(o) {}
  std::string FinalPath(const BlobDigest& d) const;
  std::string dir_;
  Options options_;
  std::atomic<int64_t> reserved_{0};  // bytes of the writes in progress
};

}  // namespace rad
