# cas/: the content-addressed store (SHA-256 digests, verified blob files): the server's blob
# store and the workers' blob cache. No gRPC.
rad_library(rad_cas SOURCES blob_store.cc DEPS rad_util OpenSSL::Crypto)
