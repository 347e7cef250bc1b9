// The blob store and radiosity.v1.BlobService over a real gRPC server on loopback: digests
// checked against known SHA-256 values, chunked uploads and downloads of multi-MiB blobs,
// the documented error codes, nothing partial left behind, restart on the same directory.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "core/util/file_util.h"
#include "rpc/blob_client.h"
#include "rpc/convert.h"
#include "server/blob_service.h"
#include "server/stream_watchdog.h"

namespace rad {
namespace {

namespace fs = std::filesystem;
using radiosity::v1::BlobService;

std::string TempDir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

std::string RandomBytes(size_t n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::string s(n, '\0');
  for (char& c : s) c = static_cast<char>(rng() & 0xff);
  return s;
}

TEST(BlobStore, DigestsMatchKnownSha256) {
  // FIPS 180-2 test vectors.
  EXPECT_EQ(DigestOf("").sha256,
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(DigestOf("abc").sha256,
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(DigestOf("abc").size_bytes, 3);
  EXPECT_FALSE(ValidateDigest(BlobDigest{"ABC", 3}, "d").ok());
  EXPECT_FALSE(ValidateDigest(BlobDigest{std::string(64, 'g'), 3}, "d").ok());
  EXPECT_FALSE(ValidateDigest(BlobDigest{std::string(64, 'a'), -1}, "d").ok());
  EXPECT_TRUE(ValidateDigest(DigestOf("abc"), "d").ok());
}

TEST(BlobStore, VerifiesBeforeVisibleAndSurvivesRestart) {
  const std::string dir = TempDir("blob_store");
  auto store = BlobStore::Open(dir);
  ASSERT_TRUE(store.ok()) << store.status();
  const std::string bytes = RandomBytes(100000, 1);
  const BlobDigest d = DigestOf(bytes);
  // Wrong bytes: rejected, nothing visible.
  {
    auto w = (*store)->StartWrite(d);
    ASSERT_TRUE(w.ok());
    std::string wrong = bytes;
    wrong[5] ^= 1;
    ASSERT_TRUE((*w)->Append(wrong.data(), wrong.size()).ok());
    const absl::Status st = (*w)->Commit();
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;
    EXPECT_NE(st.message().find("SHA-256"), std::string::npos) << st;
  }
  EXPECT_FALSE((*store)->Contains(d));
  // Too many bytes, too few bytes.
  {
    auto w = (*store)->StartWrite(d);
    EXPECT_EQ((*w)->Append((bytes + "x").data(), bytes.size() + 1).code(),
              absl::StatusCode::kInvalidArgument);
  }
  {
    auto w = (*store)->StartWrite(d);
    ASSERT_TRUE((*w)->Append(bytes.data(), 10).ok());
    EXPECT_EQ((*w)->Commit().code(), absl::StatusCode::kInvalidArgument);
  }
  // An interrupted upload (writer dropped) leaves no temporary file.
  {
    auto w = (*store)->StartWrite(d);
    ASSERT_TRUE((*w)->Append(bytes.data(), 10).ok());
  }
  EXPECT_TRUE(fs::is_empty(fs::path(dir) / "blobs" / "tmp"));
  auto put = (*store)->Put(bytes);
  ASSERT_TRUE(put.ok()) << put.status();
  EXPECT_TRUE(*put == d);
  EXPECT_TRUE((*store)->Contains(d));
  EXPECT_FALSE((*store)->Contains(BlobDigest{d.sha256, d.size_bytes + 1}));
  // Over the limit.
  auto small = BlobStore::Open(dir, BlobStore::Options{1000});
  EXPECT_EQ((*small)->StartWrite(d).status().code(), absl::StatusCode::kResourceExhausted);
  // A leftover temporary file (a crash mid-upload) is removed when the store opens again.
  std::ofstream(fs::path(dir) / "blobs" / "tmp" / "leftover") << "partial";
  auto again = BlobStore::Open(dir);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE((*again)->Contains(d));
  EXPECT_TRUE(fs::is_empty(fs::path(dir) / "blobs" / "tmp"));
  ASSERT_TRUE((*again)->Remove(d).ok());
  EXPECT_FALSE((*again)->Contains(d));
}

class BlobServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // One directory per test: ctest runs the tests of this fixture in parallel processes.
    dir_ = TempDir(std::string("blob_service_") +
                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
    auto store = BlobStore::Open(dir_ + "/server", BlobStore::Options{16 << 20});
    ASSERT_TRUE(store.ok());
    store_ = *std::move(store);
    service_ = std::make_unique<BlobServiceImpl>(store_.get());
    grpc::ServerBuilder b;
    int port = 0;
    b.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    b.RegisterService(service_.get());
    server_ = b.BuildAndStart();
    ASSERT_TRUE(server_ != nullptr);
    ASSERT_GT(port, 0);
    stub_ = BlobService::NewStub(grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                                     grpc::InsecureChannelCredentials()));
  }
  void TearDown() override {
    if (server_) server_->Shutdown();
  }
  std::string WriteFile(const std::string& name, const std::string& bytes) {
    const std::string p = dir_ + "/" + name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
  std::string dir_;
  std::unique_ptr<BlobStore> store_;
  std::unique_ptr<BlobServiceImpl> service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<BlobService::Stub> stub_;
};

TEST_F(BlobServiceTest, UploadsOnlyMissingAndDownloadsIdenticalBytes) {
  const std::string a = RandomBytes(3 * (1 << 20) + 12345, 2);  // several chunks
  const std::string b = RandomBytes(10, 3);
  const std::string pa = WriteFile("a.bin", a), pb = WriteFile("b.bin", b);
  ASSERT_TRUE(store_->Put(b).ok());  // the server already has b
  auto digests = UploadFiles(stub_.get(), {pa, pb, pa});
  ASSERT_TRUE(digests.ok()) << digests.status();
  ASSERT_EQ(digests->size(), 3u);
  EXPECT_TRUE((*digests)[0] == DigestOf(a));
  EXPECT_TRUE(store_->Contains(DigestOf(a)));
  // FindMissingBlobs now reports nothing for these, and the unknown one.
  radiosity::v1::FindMissingBlobsRequest req;
  *req.add_digests() = ToProto(DigestOf(a));
  *req.add_digests() = ToProto(DigestOf("never uploaded"));
  *req.add_digests() = ToProto(DigestOf("never uploaded"));
  radiosity::v1::FindMissingBlobsResponse resp;
  grpc::ClientContext ctx;
  ASSERT_TRUE(stub_->FindMissingBlobs(&ctx, req, &resp).ok());
  ASSERT_EQ(resp.missing_size(), 1);
  EXPECT_EQ(resp.missing(0).sha256(), DigestOf("never uploaded").sha256);
  // Download and compare.
  const std::string out = dir_ + "/a.out";
  ASSERT_TRUE(DownloadToFile(stub_.get(), DigestOf(a), out).ok());
  std::ifstream f(out, std::ios::binary);
  const std::string got((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_EQ(got, a);
}

TEST_F(BlobServiceTest, WorkerCacheFetchesOnceAndEvictsLeastRecentlyUsed) {
  auto cache = *BlobStore::Open(dir_ + "/cache");
  const std::string a = RandomBytes(300000, 5), b = RandomBytes(200000, 6);
  ASSERT_TRUE(store_->Put(a).ok());
  ASSERT_TRUE(store_->Put(b).ok());
  auto pa = FetchIntoCache(stub_.get(), cache.get(), DigestOf(a));
  ASSERT_TRUE(pa.ok()) << pa.status();
  std::ifstream f(*pa, std::ios::binary);
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>()), a);
  // Served from the cache once present, even with the server's copy gone.
  ASSERT_TRUE(store_->Remove(DigestOf(a)).ok());
  EXPECT_TRUE(FetchIntoCache(stub_.get(), cache.get(), DigestOf(a)).ok());
  ASSERT_TRUE(FetchIntoCache(stub_.get(), cache.get(), DigestOf(b)).ok());
  EXPECT_EQ(cache->TotalBytes(), 500000);
  // Make b older than a, then keep the budget at 350000: b goes (least recently used).
  fs::last_write_time(*cache->PathOf(DigestOf(b)),
                      fs::file_time_type::clock::now() - std::chrono::hours(1));
  EXPECT_EQ(cache->EvictToBudget(350000), 1);
  EXPECT_TRUE(cache->Contains(DigestOf(a)));
  EXPECT_FALSE(cache->Contains(DigestOf(b)));
  // A blob the server lacks: NOT_FOUND, and nothing left in the cache.
  const auto missing = FetchIntoCache(stub_.get(), cache.get(), DigestOf("absent"));
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound) << missing.status();
  EXPECT_TRUE(fs::is_empty(fs::path(dir_) / "cache" / "blobs" / "tmp"));
  // `keep` protects blobs in use even over the budget.
  EXPECT_EQ(cache->EvictToBudget(0, {DigestOf(a)}), 0);
  EXPECT_TRUE(cache->Contains(DigestOf(a)));
}

TEST_F(BlobServiceTest, ErrorsFollowTheContract) {
  // Download of an unknown blob: NOT_FOUND, and no partial file left.
  const absl::Status nf = DownloadToFile(stub_.get(), DigestOf("nope"), dir_ + "/nope.out");
  EXPECT_EQ(nf.code(), absl::StatusCode::kNotFound) << nf;
  EXPECT_FALSE(fs::exists(dir_ + "/nope.out"));
  EXPECT_FALSE(fs::exists(dir_ + "/nope.out.part"));
  // Malformed digest.
  {
    radiosity::v1::FindMissingBlobsRequest req;
    req.add_digests()->set_sha256("xyz");
    radiosity::v1::FindMissingBlobsResponse resp;
    grpc::ClientContext ctx;
    const grpc::Status st = stub_->FindMissingBlobs(&ctx, req, &resp);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(st.error_message().find("digests[0].sha256"), std::string::npos)
        << st.error_message();
  }
  // Upload whose bytes do not match its digest, and one over the server's limit.
  auto upload = [&](const radiosity::v1::Digest& d, const std::string& bytes) {
    grpc::ClientContext ctx;
    radiosity::v1::UploadBlobResponse resp;
    auto w = stub_->UploadBlob(&ctx, &resp);
    radiosity::v1::UploadBlobRequest msg;
    *msg.mutable_digest() = d;
    w->Write(msg);
    msg.set_data(bytes);
    w->Write(msg);
    w->WritesDone();
    return w->Finish();
  };
  const grpc::Status bad = upload(ToProto(DigestOf("right")), "wrong");
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << bad.error_message();
  EXPECT_FALSE(store_->Contains(DigestOf("right")));
  const std::string big = RandomBytes(17 << 20, 4);
  const grpc::Status over = upload(ToProto(DigestOf(big)), "");
  EXPECT_EQ(over.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << over.error_message();
  // A first message that is not a digest.
  {
    grpc::ClientContext ctx;
    radiosity::v1::UploadBlobResponse resp;
    auto w = stub_->UploadBlob(&ctx, &resp);
    radiosity::v1::UploadBlobRequest msg;
    msg.set_data("x");
    w->Write(msg);
    w->WritesDone();
    EXPECT_EQ(w->Finish().error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  // Download offset out of range.
  ASSERT_TRUE(store_->Put("hello").ok());
  {
    grpc::ClientContext ctx;
    radiosity::v1::DownloadBlobRequest req;
    *req.mutable_digest() = ToProto(DigestOf("hello"));
    req.set_offset(6);
    auto r = stub_->DownloadBlob(&ctx, req);
    radiosity::v1::DownloadBlobResponse msg;
    while (r->Read(&msg)) {
    }
    EXPECT_EQ(r->Finish().error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  EXPECT_TRUE(fs::is_empty(fs::path(dir_) / "server" / "blobs" / "tmp"));
}

// The limits a client cannot get around: a daily upload quota per client, a disk reserve,
// and uploads that stall on the client cancelled.
struct LimitedService {
  std::unique_ptr<BlobStore> store;
  std::unique_ptr<StreamWatchdog> watchdog;
  std::unique_ptr<BlobServiceImpl> service;
  std::unique_ptr<grpc::Server> server;
  std::unique_ptr<BlobService::Stub> stub;
  LimitedService(const std::string& dir, BlobStore::Options so, BlobServiceOptions bo,
                 double stall_seconds) {
    store = *BlobStore::Open(dir, so);
    watchdog = std::make_unique<StreamWatchdog>(stall_seconds);
    service = std::make_unique<BlobServiceImpl>(store.get(), nullptr, bo, watchdog.get());
    grpc::ServerBuilder b;
    int port = 0;
    b.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    b.RegisterService(service.get());
    server = b.BuildAndStart();
    stub = BlobService::NewStub(grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                                    grpc::InsecureChannelCredentials()));
  }
  ~LimitedService() { server->Shutdown(); }
};

TEST(BlobServiceLimits, EachClientHasADailyUploadQuota) {
  const std::string dir = TempDir("blob_quota");
  BlobServiceOptions bo;
  bo.max_client_bytes_per_day = 100;
  LimitedService s(dir + "/server", {}, bo, 60);
  const std::string a = dir + "/a.bin", b = dir + "/b.bin";
  std::ofstream(a, std::ios::binary) << RandomBytes(60, 1);
  std::ofstream(b, std::ios::binary) << RandomBytes(60, 2);
  ASSERT_TRUE(UploadFiles(s.stub.get(), {a}).ok());
  auto over = UploadFiles(s.stub.get(), {b});
  ASSERT_FALSE(over.ok());
  EXPECT_EQ(over.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(over.status().message().find("would pass its quota"), std::string::npos)
      << over.status();
  EXPECT_TRUE(UploadFiles(s.stub.get(), {a}).ok()) << "a blob already stored costs nothing";
}

TEST(BlobServiceLimits, WritesThatWouldEatTheDiskReserveAreRefused) {
  const std::string dir = TempDir("blob_reserve");
  const int64_t free_now = *FreeDiskBytes(::testing::TempDir());
  BlobStore::Options o;
  o.min_free_bytes = free_now + (1ll << 40);  // more than the disk has: full by the reserve
  auto store = *BlobStore::Open(dir, o);
  auto w = store->Put("x");
  ASSERT_FALSE(w.ok());
  EXPECT_EQ(w.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(w.status().message().find("data disk nearly full"), std::string::npos) << w.status();
  EXPECT_FALSE(store->CheckFreeSpace(0).ok());
  o.min_free_bytes = 1;
  auto roomy = *BlobStore::Open(dir, o);
  EXPECT_TRUE(roomy->Put("x").ok());
  EXPECT_TRUE(roomy->CheckFreeSpace(0).ok());
}

TEST(BlobServiceLimits, AnUploadThatStallsIsCancelled) {
  const std::string dir = TempDir("blob_stall");
  LimitedService s(dir + "/server", {}, {}, 0.3);
  const std::string bytes = RandomBytes(100, 3);
  grpc::ClientContext ctx;
  radiosity::v1::UploadBlobResponse resp;
  auto writer = s.stub->UploadBlob(&ctx, &resp);
  radiosity::v1::UploadBlobRequest first;
  *first.mutable_digest() = ToProto(DigestOf(bytes));
  ASSERT_TRUE(writer->Write(first));
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // and sends nothing more
  const grpc::Status st = writer->Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::CANCELLED) << st.error_message();
  EXPECT_EQ(s.watchdog->cancelled(), 1);
  EXPECT_FALSE(s.store->Contains(DigestOf(bytes)));
  EXPECT_TRUE(fs::is_empty(fs::path(dir) / "server" / "blobs" / "tmp"));
}

}  // namespace
}  // namespace rad
