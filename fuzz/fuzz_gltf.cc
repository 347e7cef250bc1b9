// libFuzzer: the glTF loader (JSON .gltf, or binary .glb when the input starts with "glTF")
// as the server runs it (references confined, small limits). The directory also holds
// b.bin (256 bytes: floats and indices) and t.png (2x2) for external references.
#include <cstdint>
#include <string>

#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rad;
  const std::string& dir = fuzz::ScratchDir("fuzz_gltf");
  static const bool files = [&] {
    fuzz::Write(dir + "/t.png", std::string(fuzz::kTinyPng, sizeof(fuzz::kTinyPng)));
    std::string bin(256, '\0');
    for (size_t i = 0; i < bin.size(); ++i) bin[i] = static_cast<char>(i * 37);
    fuzz::Write(dir + "/b.bin", bin);
    return true;
  }();
  (void)files;
  const std::string in(reinterpret_cast<const char*>(data), size);
  const std::string path = dir + (in.rfind("glTF", 0) == 0 ? "/scene.glb" : "/scene.gltf");
  fuzz::Write(path, in);
  auto scene = LoadScene(path, fuzz::FuzzLimits());
  if (scene.ok()) fuzz::CheckScene(*scene);
  return 0;
}
