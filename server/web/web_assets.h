// The web UI's files (web/static and the esbuild bundles of web/src), compiled into rad-server
// (cmake/EmbedFiles.cmake), so a container needs nothing beside the binary.
#pragma once

#include <cstddef>
#include <string_view>

namespace rad {

struct WebAsset {
  const char* name;          // file name: "index.html", "viewer.js", "style.css", ...
  const char* content_type;  // with charset for text
  const unsigned char* data;
  size_t size;
};

// nullptr when there is no such file.
const WebAsset* FindWebAsset(std::string_view name);

}  // namespace rad
