#include "cas/blob_store.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/util/file_util.h"

namespace rad {
namespace fs = std::filesystem;

namespace {

std::string Errno(const std::string& what) {
  return absl::StrCat(what, ": ", std::strerror(errno));
}

// fsync of a directory: makes the entries renamed or created in it durable.
absl::Status FsyncDirectory(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return absl::InternalError(Errno(dir.string()));
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) return absl::InternalError(Errno(dir.string()));
  return absl::OkStatus();
}

std::string UniqueSuffix() {
  static std::atomic<uint64_t> counter{0};
  static const uint64_t salt = std::random_device{}();
  return absl::StrCat(getpid(), ".", salt % 1000000, ".", counter.fetch_add(1));
}

}  // namespace

absl::Status ValidateDigest(const BlobDigest& d, const std::string& field) {
  if (d.sha256.size() != 64)
    return absl::InvalidArgumentError(
        absl::StrCat(field, ".sha256: needs 64 hex characters, got ", d.sha256.size()));
  for (char c : d.sha256)
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f')))
      return absl::InvalidArgumentError(
          absl::StrCat(field, ".sha256: '", d.sha256, "' is not lowercase hexadecimal"));
  if (d.size_bytes < 0)
    return absl::InvalidArgumentError(
        absl::StrCat(field, ".size_bytes=", d.size_bytes, ": must be >= 0"));
  return absl::OkStatus();
}

BlobDigest DigestOf(const std::string& bytes) {
  Sha256 h;
  h.Update(bytes.data(), bytes.size());
  return BlobDigest{h.HexDigest(), static_cast<int64_t>(bytes.size())};
}

absl::StatusOr<BlobDigest> DigestOfFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return absl::NotFoundError(absl::StrCat(path, ": cannot open"));
  Sha256 h;
  std::vector<char> buf(1 << 20);
  int64_t total = 0;
  while (f) {
    f.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize n = f.gcount();
    if (n <= 0) break;
    h.Update(buf.data(), static_cast<size_t>(n));
    total += n;
  }
  if (f.bad()) return absl::DataLossError(absl::StrCat(path, ": read error"));
  return BlobDigest{h.HexDigest(), total};
}

absl::StatusOr<std::unique_ptr<BlobStore>> BlobStore::Open(const std::string& dir, Options o) {
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "blobs", ec);
  if (ec) return absl::PermissionDeniedError(absl::StrCat(dir, "/blobs: ", ec.message()));
  fs::create_directories(fs::path(dir) / "blobs" / "tmp", ec);
  if (ec) return absl::PermissionDeniedError(absl::StrCat(dir, "/blobs/tmp: ", ec.message()));
  // Uploads a crash interrupted.
  for (const auto& e : fs::directory_iterator(fs::path(dir) / "blobs" / "tmp", ec))
    fs::remove(e.path(), ec);
  return std::unique_ptr<BlobStore>(new BlobStore(dir, o));
}

std::string BlobStore::FinalPath(const BlobDigest& d) const {
  return (fs::path(dir_) / "blobs" / d.sha256.substr(0, 2) / d.sha256).string();
}

bool BlobStore::Contains(const BlobDigest& d) const {
  if (!ValidateDigest(d, "digest").ok()) return false;
  struct stat st;
  return ::stat(FinalPath(d).c_str(), &st) == 0 && st.st_size == d.size_bytes;
}

absl::StatusOr<std::string> BlobStore::PathOf(const BlobDigest& d) const {
  if (auto st = ValidateDigest(d, "digest"); !st.ok()) return st;
  if (!Contains(d))
    return absl::NotFoundError(
        absl::StrCat("blob ", d.sha256, "/", d.size_bytes, " is not stored"));
  return FinalPath(d);
}

absl::StatusOr<std::unique_ptr<BlobStore::Writer>> BlobStore::StartWrite(const BlobDigest& d) {
  if (auto st = ValidateDigest(d, "digest"); !st.ok()) return st;
  if (d.size_bytes > options_.max_blob_bytes)
    return absl::ResourceExhaustedError(absl::StrCat("digest.size_bytes=", d.size_bytes,
                                                     ": over the upload limit of ",
                                                     options_.max_blob_bytes, " bytes"));
  if (auto st = CheckFreeSpace(d.size_bytes); !st.ok()) return st;
  std::unique_ptr<Writer> w(new Writer());
  w->store_ = this;
  w->digest_ = d;
  w->reserved_ = d.size_bytes;
  reserved_ += d.size_bytes;
  w->temp_path_ = (fs::path(dir_) / "blobs" / "tmp" / (d.sha256 + "." + UniqueSuffix())).string();
  w->fd_ = ::open(w->temp_path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (w->fd_ < 0) return absl::InternalError(Errno(w->temp_path_));
  return w;
}

absl::Status BlobStore::CheckFreeSpace(int64_t bytes) const {
  if (options_.min_free_bytes <= 0) return absl::OkStatus();
  auto avail = FreeDiskBytes(dir_);
  if (!avail.ok()) return avail.status();
  const int64_t left = *avail - reserved_.load() - bytes;
  if (left >= options_.min_free_bytes) return absl::OkStatus();
  return absl::ResourceExhaustedError(absl::StrFormat(
      "data disk nearly full: %.1f MiB free (%.1f MiB of it promised to uploads in progress); "
      "%d bytes more would leave less than the %.1f MiB reserve (rad-server --min-free-disk-mb)",
      *avail / 1048576.0, reserved_.load() / 1048576.0, bytes,
      options_.min_free_bytes / 1048576.0));
}

BlobStore::Writer::~Writer() {
  if (store_) store_->reserved_ -= reserved_;
  if (fd_ >= 0) ::close(fd_);
  if (!done_) ::unlink(temp_path_.c_str());
}

absl::Status BlobStore::Writer::Append(const void* data, size_t n) {
  if (done_) return absl::FailedPreconditionError("blob writer already committed");
  if (written_ + static_cast<int64_t>(n) > digest_.size_bytes)
    return absl::InvalidArgumentError(
        absl::StrCat("data: more than digest.size_bytes=", digest_.size_bytes, " bytes"));
  const char* p = static_cast<const char*>(data);
  size_t left = n;
  while (left > 0) {
    const ssize_t k = ::write(fd_, p, left);
    if (k < 0) {
      if (errno == EINTR) continue;
      if (errno == ENOSPC) return absl::ResourceExhaustedError(Errno("blob store disk"));
      return absl::InternalError(Errno(temp_path_));
    }
    p += k;
    left -= static_cast<size_t>(k);
  }
  hash_.Update(data, n);
  written_ += static_cast<int64_t>(n);
  return absl::OkStatus();
}

absl::Status BlobStore::Writer::Commit() {
  if (done_) return absl::FailedPreconditionError("blob writer already committed");
  if (written_ != digest_.size_bytes)
    return absl::InvalidArgumentError(absl::StrCat(
        "data: ", written_, " bytes received, digest.size_bytes=", digest_.size_bytes));
  const std::string got = hash_.HexDigest();
  if (got != digest_.sha256)
    return absl::InvalidArgumentError(
        absl::StrCat("data: SHA-256 is ", got, ", not digest.sha256=", digest_.sha256));
  if (::fsync(fd_) != 0) return absl::InternalError(Errno(temp_path_));
  ::close(fd_);
  fd_ = -1;
  const std::string final_path = store_->FinalPath(digest_);
  const fs::path dir = fs::path(final_path).parent_path();
  std::error_code ec;
  const bool made = fs::create_directories(dir, ec);
  if (ec) return absl::InternalError(absl::StrCat(final_path, ": ", ec.message()));
  if (::rename(temp_path_.c_str(), final_path.c_str()) != 0)
    return absl::InternalError(Errno(final_path));
  // The rename (and a new fan-out directory) durable too, before the caller records the
  // digest in the job store (synchronous=FULL): after a power cut no succeeded job names a
  // blob whose directory entry was lost.
  if (auto st = FsyncDirectory(dir); !st.ok()) return st;
  if (made)
    if (auto st = FsyncDirectory(dir.parent_path()); !st.ok()) return st;
  done_ = true;
  return absl::OkStatus();
}

absl::StatusOr<BlobDigest> BlobStore::Put(const std::string& bytes) {
  const BlobDigest d = DigestOf(bytes);
  if (Contains(d)) {
    Touch(d);
    return d;
  }
  auto w = StartWrite(d);
  if (!w.ok()) return w.status();
  if (auto st = (*w)->Append(bytes.data(), bytes.size()); !st.ok()) return st;
  if (auto st = (*w)->Commit(); !st.ok()) return st;
  return d;
}

absl::Status BlobStore::Remove(const BlobDigest& d) {
  if (auto st = ValidateDigest(d, "digest"); !st.ok()) return st;
  std::error_code ec;
  fs::remove(FinalPath(d), ec);
  if (ec) return absl::InternalError(absl::StrCat(FinalPath(d), ": ", ec.message()));
  return absl::OkStatus();
}

int64_t BlobStore::TotalBytes() const {
  int64_t total = 0;
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(fs::path(dir_) / "blobs", ec))
    if (e.is_regular_file(ec) && e.path().parent_path().filename() != "tmp")
      total += static_cast<int64_t>(e.file_size(ec));
  return total;
}

void BlobStore::Touch(const BlobDigest& d) {
  if (!ValidateDigest(d, "digest").ok()) return;
  std::error_code ec;
  fs::last_write_time(FinalPath(d), fs::file_time_type::clock::now(), ec);
}

int BlobStore::EvictToBudget(int64_t max_bytes, const std::vector<BlobDigest>& keep) {
  struct Candidate {
    fs::file_time_type time;
    int64_t size;
    fs::path path;
  };
  std::vector<Candidate> entries;
  int64_t total = 0;
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(fs::path(dir_) / "blobs", ec)) {
    if (!e.is_regular_file(ec) || e.path().parent_path().filename() == "tmp") continue;
    const int64_t size = static_cast<int64_t>(e.file_size(ec));
    total += size;
    bool kept = false;
    for (const BlobDigest& k : keep) kept |= e.path().filename() == k.sha256;
    if (!kept) entries.push_back({e.last_write_time(ec), size, e.path()});
  }
  std::sort(entries.begin(), entries.end(),
            [](const Candidate& a, const Candidate& b) { return a.time < b.time; });
  int removed = 0;
  for (const Candidate& e : entries) {
    if (total <= max_bytes) break;
    if (fs::remove(e.path, ec)) {
      total -= e.size;
      ++removed;
    }
  }
  return removed;
}

absl::StatusOr<BlobDigest> BlobStore::PutFile(const std::string& path) {
  auto d = DigestOfFile(path);
  if (!d.ok()) return d.status();
  if (Contains(*d)) {
    Touch(*d);
    return *d;
  }
  auto w = StartWrite(*d);
  if (!w.ok()) return w.status();
  std::ifstream f(path, std::ios::binary);
  std::string buf(1 << 20, '\0');
  while (f) {
    f.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    if (f.gcount() <= 0) break;
    if (auto st = (*w)->Append(buf.data(), static_cast<size_t>(f.gcount())); !st.ok()) return st;
  }
  if (auto st = (*w)->Commit(); !st.ok()) return st;
  return *d;
}

std::vector<BlobStore::Entry> BlobStore::List() const {
  std::vector<Entry> out;
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(fs::path(dir_) / "blobs", ec)) {
    if (!e.is_regular_file(ec) || e.path().parent_path().filename() == "tmp") continue;
    struct stat st {};
    if (::stat(e.path().c_str(), &st) != 0) continue;
    out.push_back({{e.path().filename().string(), static_cast<int64_t>(st.st_size)},
                   static_cast<double>(st.st_mtim.tv_sec) + 1e-9 * st.st_mtim.tv_nsec});
  }
  return out;
}

}  // namespace rad
