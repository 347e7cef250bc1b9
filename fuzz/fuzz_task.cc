// libFuzzer: what a worker decodes from the server (a leased Task, its gather points, a
// lightmap blob, the bake and trace contexts' file lists) and what the server decodes from
// a worker (results, checked against their task before they are recorded). The first input
// byte picks the decoder; the rest is its input (for results: a 2-byte payload length, the
// task payload, then the result).
#include <cmath>
#include <cstdint>
#include <string>

#include "core/scene/scene_files.h"
#include "fuzz/fuzz_util.h"
#include "rpc/task_codec.h"

#include <google/protobuf/stubs/logging.h>

namespace pb = radiosity::v1;

// protobuf logs every string field with invalid UTF-8 it parses: quiet, the parse result is
// what is tested.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  google::protobuf::SetLogHandler(
      [](google::protobuf::LogLevel, const char*, int, const std::string&) {});
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rad;
  if (size < 1) return 0;
  const std::string in(reinterpret_cast<const char*>(data) + 1, size - 1);
  switch (data[0] % 6) {
    case 0: {
      pb::Task task;
      if (!task.ParseFromString(in)) return 0;
      if (task.has_gather()) {
        auto points = UnpackPoints(task.gather().points());
        if (points.ok())
          for (const GatherPoint& p : *points)
            RAD_FUZZ_CHECK(std::isfinite(p.position.x) && std::isfinite(p.normal.x),
                           "a non-finite point was unpacked");
      }
      return 0;
    }
    case 1: {
      auto lm = UnpackLightmap(in);
      if (lm.ok())
        RAD_FUZZ_CHECK(lm->texels.size() == static_cast<size_t>(lm->width) * lm->height * lm->pages,
                       "%dx%dx%d lightmap with %zu texels", lm->width, lm->height, lm->pages,
                       lm->texels.size());
      return 0;
    }
    case 2:
    case 3: {
      google::protobuf::RepeatedPtrField<pb::SceneFile> files;
      pb::BakeContext bake;
      pb::TraceContext trace;
      if (data[0] % 6 == 2 ? bake.ParseFromString(in) : trace.ParseFromString(in))
        files = data[0] % 6 == 2 ? bake.files() : trace.files();
      for (int i = 0; i < files.size(); ++i) {
        if (!ValidateSceneFileName(files[i].name(), "files").ok()) continue;
        const std::string& n = files[i].name();
        RAD_FUZZ_CHECK(!n.empty() && n[0] != '/', "accepted file name '%s'", n.c_str());
        for (size_t a = 0; a <= n.size();) {  // no empty, "." or ".." component
          const size_t b = std::min(n.find('/', a), n.size());
          const std::string part = n.substr(a, b - a);
          RAD_FUZZ_CHECK(!part.empty() && part != "." && part != "..", "accepted file name '%s'",
                         n.c_str());
          a = b + 1;
        }
      }
      return 0;
    }
    default: {
      if (in.size() < 2) return 0;
      const size_t n = (static_cast<uint8_t>(in[0]) << 8 | static_cast<uint8_t>(in[1]));
      const std::string rest = in.substr(2);
      const std::string payload = rest.substr(0, std::min(n, rest.size()));
      const std::string result = rest.substr(payload.size());
      if (data[0] % 6 == 4)
        (void)ValidateGatherResult(payload, result);
      else
        (void)ValidateTraceTileResult(payload, result);
      return 0;
    }
  }
}
