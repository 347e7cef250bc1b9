// Incremental SHA-256 (OpenSSL EVP): blob digests (cas/), bake and transport keys.
#pragma once

#include <cstddef>
#include <string>

namespace rad {

class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void Update(const void* data, size_t n);
  std::string HexDigest();  // finishes; call once

 private:
  void* ctx_;
};

}  // namespace rad
