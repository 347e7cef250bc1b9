// Tokens in gRPC metadata (`authorization: Bearer <token>`) that separate clients from
// workers. Without tokens configured every call is allowed (rad-server only allows that on
// loopback addresses and Unix sockets, or with --insecure). Token files hold one token on
// their first line (at least 16 characters). Comparison is constant-time.
#pragma once

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "absl/status/statusor.h"
#include "core/util/build_info.h"  // BuildVersion(): workers must be the server's build

namespace rad {

enum class Role { kClient, kWorker, kAny };

class Authorizer {
 public:
  Authorizer(std::string client_token, std::string worker_token)
      : client_(std::move(client_token)), worker_(std::move(worker_token)) {}
  bool enabled() const { return !client_.empty() || !worker_.empty(); }
  // OK or UNAUTHENTICATED (naming what is missing, never the token).
  grpc::Status Check(const grpc::ServerContextBase& ctx, Role role) const;

 private:
  std::string client_, worker_;
};

// Reads a token file: INVALID_ARGUMENT for an empty or short token, NOT_FOUND for a missing file.
absl::StatusOr<std::string> ReadTokenFile(const std::string& path);

// Compares secrets in time that depends only on their lengths.
bool ConstantTimeEqual(const std::string& a, const std::string& b);

// `bytes` bytes from OpenSSL's RAND_bytes as lower-case hex (2 * bytes digits), "" if the
// generator fails (callers refuse to go on without a secret).
std::string RandomHex(int bytes);

// Whether a listen address is a Unix socket or a loopback address (tokens optional there):
// "unix:PATH", or HOST:PORT / [HOST]:PORT whose host is "localhost", an IPv4 literal in
// 127.0.0.0/8 or ::1. Host names (127.evil.example) are not loopback.
bool IsLocalAddress(const std::string& address);

// Tokens never cross a network in plaintext: OK when there is no token, the address is local
// (IsLocalAddress), TLS is on, or `insecure` (the user's explicit --insecure); else
// FAILED_PRECONDITION naming `address` and the flags that fix it (`tls_flags`: the TLS
// options of the program asking, e.g. "--tls-cert/--tls-key" or "--tls-ca").
absl::Status CheckTokenTransport(const std::string& address, bool has_token, bool tls,
                                 bool insecure, const std::string& tls_flags);

// The PEM text of a --tls-ca file: NOT_FOUND when it cannot be read, INVALID_ARGUMENT when it
// holds no certificate (never a silent fall-back to the system's roots).
absl::StatusOr<std::string> ReadCaFile(const std::string& path);

// A channel to `target` ("unix:PATH" or "HOST:PORT") that sends `token` (if not empty) with
// every call; TLS when `ca_pem` (ReadCaFile) is not empty (the server's certificate must
// verify against it; `tls_name` overrides the name checked).
std::shared_ptr<grpc::Channel> MakeChannel(const std::string& target, const std::string& token,
                                           const std::string& ca_pem = "",
                                           const std::string& tls_name = "");

}  // namespace rad
