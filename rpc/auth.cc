#include "rpc/auth.h"

#include <arpa/inet.h>
#include <netinet/in.h>

#include <fstream>

#include <grpcpp/support/client_interceptor.h>
#include <openssl/rand.h>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "core/util/file_util.h"

namespace rad {

bool ConstantTimeEqual(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char d = 0;
  for (size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
  return d == 0;
}

std::string RandomHex(int bytes) {
  std::string raw(static_cast<size_t>(bytes), '\0');
  if (RAND_bytes(reinterpret_cast<unsigned char*>(raw.data()), bytes) != 1) return "";
  std::string hex;
  for (unsigned char b : raw) absl::StrAppend(&hex, absl::Hex(b, absl::kZeroPad2));
  return hex;
}

namespace {

class TokenInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit TokenInterceptor(const std::string& header) : header_(header) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* m) override {
    if (m->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::PRE_SEND_INITIAL_METADATA))
      m->GetSendInitialMetadata()->insert({"authorization", header_});
    m->Proceed();
  }

 private:
  const std::string& header_;
};

class TokenInterceptorFactory final : public grpc::experimental::ClientInterceptorFactoryInterface {
 public:
  explicit TokenInterceptorFactory(const std::string& token) : header_("Bearer " + token) {}
  grpc::experimental::Interceptor* CreateClientInterceptor(
      grpc::experimental::ClientRpcInfo*) override {
    return new TokenInterceptor(header_);
  }

 private:
  std::string header_;
};

}  // namespace

grpc::Status Authorizer::Check(const grpc::ServerContextBase& ctx, Role role) const {
  if (!enabled()) return grpc::Status::OK;
  const auto& md = ctx.client_metadata();
  auto it = md.find("authorization");
  if (it == md.end())
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        "this server needs a token (metadata 'authorization: Bearer TOKEN'; "
                        "rad: --token-file or RAD_TOKEN_FILE)");
  std::string value(it->second.data(), it->second.size());
  absl::string_view v = value;
  if (!absl::ConsumePrefix(&v, "Bearer "))
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        "authorization metadata must be 'Bearer TOKEN'");
  const std::string token(v);
  const bool client_ok = !client_.empty() && ConstantTimeEqual(token, client_);
  const bool worker_ok = !worker_.empty() && ConstantTimeEqual(token, worker_);
  const bool ok = role == Role::kClient   ? client_ok
                  : role == Role::kWorker ? worker_ok
                                          : client_ok || worker_ok;
  if (!ok)
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        role == Role::kWorker   ? "not a valid worker token"
                        : role == Role::kClient ? "not a valid client token"
                                                : "not a valid token");
  return grpc::Status::OK;
}

absl::StatusOr<std::string> ReadTokenFile(const std::string& path) {
  std::ifstream f(path);
  if (!f) return absl::NotFoundError(absl::StrCat(path, ": cannot read the token file"));
  std::string line;
  std::getline(f, line);
  const std::string token(absl::StripAsciiWhitespace(line));
  if (token.size() < 16)
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": the token must be at least 16 characters on the first line"));
  return token;
}

absl::Status CheckTokenTransport(const std::string& address, bool has_token, bool tls,
                                 bool insecure, const std::string& tls_flags) {
  if (!has_token || tls || insecure || IsLocalAddress(address)) return absl::OkStatus();
  return absl::FailedPreconditionError(
      absl::StrCat(address,
                   " is not a loopback address or Unix socket: the token would cross "
                   "the network in plaintext; give ",
                   tls_flags, " (TLS), or --insecure"));
}

bool IsLocalAddress(const std::string& a) {
  if (absl::StartsWith(a, "unix:")) return true;
  // HOST:PORT or [IPV6]:PORT; the host must be "localhost" or a loopback IP literal (a name
  // such as 127.evil.example resolves anywhere).
  std::string host;
  if (absl::StartsWith(a, "[")) {
    const size_t close = a.find(']');
    if (close == std::string::npos || a.compare(close + 1, 1, ":") != 0) return false;
    host = a.substr(1, close - 1);
  } else {
    const size_t colon = a.rfind(':');
    if (colon == std::string::npos || a.find(':') != colon) return false;
    host = a.substr(0, colon);
  }
  if (host == "localhost") return true;
  in_addr v4{};
  if (inet_pton(AF_INET, host.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  if (inet_pton(AF_INET6, host.c_str(), &v6) == 1) return IN6_IS_ADDR_LOOPBACK(&v6);
  return false;
}

absl::StatusOr<std::string> ReadCaFile(const std::string& path) {
  auto pem = ReadFileBytes(path);
  if (!pem.ok()) return absl::NotFoundError(absl::StrCat("--tls-ca ", pem.status().message()));
  if (!absl::StrContains(*pem, "-----BEGIN CERTIFICATE-----"))
    return absl::InvalidArgumentError(
        absl::StrCat("--tls-ca ", path, ": no PEM certificate in it"));
  return *pem;
}

std::shared_ptr<grpc::Channel> MakeChannel(const std::string& target, const std::string& token,
                                           const std::string& ca_pem, const std::string& tls_name) {
  std::shared_ptr<grpc::ChannelCredentials> creds;
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetMaxSendMessageSize(64 << 20);
  if (!ca_pem.empty()) {
    grpc::SslCredentialsOptions o;
    o.pem_root_certs = ca_pem;
    creds = grpc::SslCredentials(o);
    if (!tls_name.empty()) args.SetSslTargetNameOverride(tls_name);
  } else {
    creds = grpc::InsecureChannelCredentials();
  }
  if (token.empty()) return grpc::CreateCustomChannel(target, creds, args);
  std::vector<std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>> f;
  f.push_back(std::make_unique<TokenInterceptorFactory>(token));
  return grpc::experimental::CreateCustomChannelWithInterceptors(target, creds, args, std::move(f));
}

}  // namespace rad
