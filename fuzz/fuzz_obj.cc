// libFuzzer: the OBJ/MTL loader as the server runs it (references confined to the scene's
// directory, small limits). Input: the OBJ text, optionally followed by a line "#--mtl--" and
// the text of m.mtl; the directory also holds t.png (a 2x2 texture) for map_Kd.
#include <cstdint>
#include <string>

#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rad;
  const std::string& dir = fuzz::ScratchDir("fuzz_obj");
  static const bool png = [&] {
    fuzz::Write(dir + "/t.png", std::string(fuzz::kTinyPng, sizeof(fuzz::kTinyPng)));
    return true;
  }();
  (void)png;
  const std::string in(reinterpret_cast<const char*>(data), size);
  const size_t split = in.find("#--mtl--");
  fuzz::Write(dir + "/scene.obj", in.substr(0, split));
  fuzz::Write(dir + "/m.mtl", split == std::string::npos ? "" : in.substr(split + 8));
  auto scene = LoadScene(dir + "/scene.obj", fuzz::FuzzLimits());
  if (scene.ok()) fuzz::CheckScene(*scene);
  return 0;
}
