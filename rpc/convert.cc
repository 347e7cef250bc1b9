#include "rpc/convert.h"

namespace rad {

BlobDigest FromProto(const radiosity::v1::Digest& d) { return {d.sha256(), d.size_bytes()}; }

radiosity::v1::Digest ToProto(const BlobDigest& d) {
  radiosity::v1::Digest m;
  m.set_sha256(d.sha256);
  m.set_size_bytes(d.size_bytes);
  return m;
}

std::string GlRendererId(const std::string& renderer, const std::string& version) {
  return renderer + " / " + version;
}

GlRendererParts SplitGlRendererId(const std::string& id) {
  const size_t slash = id.find(" / ");
  if (slash == std::string::npos) return {id, ""};
  return {id.substr(0, slash), id.substr(slash + 3)};
}

bool IsTerminal(radiosity::v1::JobState s) {
  return s == radiosity::v1::JOB_STATE_SUCCEEDED || s == radiosity::v1::JOB_STATE_FAILED ||
         s == radiosity::v1::JOB_STATE_CANCELLED;
}

}  // namespace rad
