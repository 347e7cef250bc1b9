// DecodeTexture (core/scene/loader_internal.h): the formats it reads (by content, not name),
// the limits it checks from the header before allocating, and the strip decode's values.
#include <cstring>
#include <filesystem>
#include <fstream>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include "core/scene/loader_internal.h"
#include "core/util/file_util.h"

namespace rad::scene_internal {
namespace {

namespace fs = std::filesystem;

std::string Dir() {
  const ::testing::TestInfo* t = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path d = fs::path(::testing::TempDir()) / "rad_texture_decode_test" / t->name();
  fs::create_directories(d);
  return d.string();
}

// A width x height image in `format` (OpenImageIO's name for it) with `nc` channels and float
// value (x + 2y) / 1000 + c / 10 in channel c, or 8-bit where `format` is png/jpeg/bmp/tga.
std::string WriteImage(const std::string& name, const std::string& format, int width, int height,
                       int nc, int tile = 0) {
  const std::string path = (fs::path(Dir()) / name).string();
  auto out = OIIO::ImageOutput::create(format);
  EXPECT_TRUE(out) << format;
  if (!out) return path;
  const bool eight = format != "openexr" && format != "hdr";
  OIIO::ImageSpec spec(width, height, nc, eight ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT);
  if (tile) spec.tile_width = spec.tile_height = tile;
  std::vector<float> px(static_cast<size_t>(width) * height * nc);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      for (int c = 0; c < nc; ++c)
        px[(static_cast<size_t>(y) * width + x) * nc + c] = (x + 2 * y) / 1000.0f + c / 10.0f;
  EXPECT_TRUE(out->open(path, spec)) << out->geterror();
  EXPECT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, px.data())) << out->geterror();
  EXPECT_TRUE(out->close());
  return path;
}

std::vector<unsigned char> Bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

TEST(TextureDecode, ReadsTheFourFormatsByContentFromFilesAndMemory) {
  for (const std::string format : {"png", "jpeg", "openexr", "hdr"}) {
    // The name says nothing: the bytes pick the reader.
    const std::string path = WriteImage("image.dat", format, 8, 4, 3);
    SceneLimits limits;
    uint64_t texels = 0;
    auto file = DecodeTexture("t", path, nullptr, limits, &texels);
    ASSERT_TRUE(file.ok()) << format << ": " << file.status();
    EXPECT_EQ(file->width, 8);
    EXPECT_EQ(file->height, 4);
    EXPECT_EQ(texels, 32u);
    const std::vector<unsigned char> bytes = Bytes(path);
    auto mem = DecodeTexture("t", "embedded.png", &bytes, limits, &texels);
    ASSERT_TRUE(mem.ok()) << format << " from memory: " << mem.status();
    EXPECT_EQ(texels, 64u);
    ASSERT_EQ(mem->texels.size(), file->texels.size());
    for (size_t i = 0; i < mem->texels.size(); ++i) EXPECT_EQ(mem->texels[i], file->texels[i]);
    if (format == "openexr") {  // float: linear, exact; texel (7, 3): (7 + 6) / 1000 + c / 10
      EXPECT_FALSE(file->from_srgb);
      EXPECT_FLOAT_EQ(file->texels[3 * 8 + 7].g, 0.013f + 0.1f);
    }
  }
}

TEST(TextureDecode, OtherFormatsAreRefusedWhateverTheirName) {
  for (const std::string format : {"bmp", "targa", "tiff"}) {
    const std::string path = WriteImage("looks_like.png", format, 4, 4, 3);
    uint64_t texels = 0;
    auto t = DecodeTexture("map_Kd of material 'm'", path, nullptr, SceneLimits{}, &texels);
    ASSERT_FALSE(t.ok()) << format;
    EXPECT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(t.status().message().find("not a PNG, JPEG, OpenEXR or Radiance HDR"),
              std::string::npos)
        << t.status();
    EXPECT_NE(t.status().message().find("map_Kd of material 'm'"), std::string::npos);
    EXPECT_EQ(texels, 0u);
  }
}

TEST(TextureDecode, ChannelsAreCapped) {
  const std::string path = WriteImage("five.exr", "openexr", 4, 4, 5);
  uint64_t texels = 0;
  auto t = DecodeTexture("t", path, nullptr, SceneLimits{}, &texels);
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(t.status().message().find("5 channels (at most 4)"), std::string::npos) << t.status();
  SceneLimits more;
  more.max_texture_channels = 5;
  EXPECT_TRUE(DecodeTexture("t", path, nullptr, more, &texels).ok());
}

TEST(TextureDecode, TheScenesTotalIsCapped) {
  const std::string path = WriteImage("a.png", "png", 4, 4, 3);
  SceneLimits limits;
  limits.max_scene_texture_pixels = 40;
  uint64_t texels = 0;
  EXPECT_TRUE(DecodeTexture("first", path, nullptr, limits, &texels).ok());
  EXPECT_TRUE(DecodeTexture("second", path, nullptr, limits, &texels).ok());
  auto third = DecodeTexture("third", path, nullptr, limits, &texels);
  ASSERT_FALSE(third.ok());
  EXPECT_EQ(third.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(third.status().message().find("the scene's textures hold 48 texels, over the limit "
                                          "of 40"),
            std::string::npos)
      << third.status();
  EXPECT_EQ(texels, 32u);  // the refused one is not counted
}

// A PNG whose header claims 16384 x 16384 (1 GiB of 8-bit RGBA; 3 GiB once decoded to float
// RGB) with one row of pixel data: refused from the header, before anything is allocated.
// A PNG of width x height, colour type `type` (2 RGB, 6 RGBA), 8 bits, from `rows` (each row's
// filter byte and pixels, concatenated); `rows` may stop short of the image.
std::string Png(uint32_t width, uint32_t height, char type, const std::string& rows) {
  std::string png("\x89PNG\r\n\x1a\n", 8);
  auto chunk = [&](const char* tag, const std::string& data) {
    const uint32_t n = static_cast<uint32_t>(data.size());
    png += {char(n >> 24), char(n >> 16), char(n >> 8), char(n)};
    const std::string body = std::string(tag, 4) + data;
    png += body;
    const uint32_t crc =
        crc32(0, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size()));
    png += {char(crc >> 24), char(crc >> 16), char(crc >> 8), char(crc)};
  };
  const std::string ihdr = {char(width >> 24),
                            char(width >> 16),
                            char(width >> 8),
                            char(width),
                            char(height >> 24),
                            char(height >> 16),
                            char(height >> 8),
                            char(height),
                            8,
                            type,
                            0,
                            0,
                            0};
  chunk("IHDR", ihdr);
  std::string z(compressBound(rows.size()), '\0');
  uLongf zn = z.size();
  EXPECT_EQ(compress(reinterpret_cast<Bytef*>(z.data()), &zn,
                     reinterpret_cast<const Bytef*>(rows.data()), rows.size()),
            Z_OK);
  chunk("IDAT", z.substr(0, zn));
  chunk("IEND", "");
  return png;
}

// Colour under alpha is the colour as stored (OpenImageIO premultiplies unless told not to):
// a mask's hole keeps its texel's colour, so bilinear lookups beside it are not darkened and
// an OPAQUE material's texture shows no black where its alpha channel is 0.
TEST(TextureDecode, ColourDoesNotDependOnAlpha) {
  const std::string rows = {0,  char(200), 100,       50,  0,  char(200), 100,
                            50, 64,        char(200), 100, 50, char(255)};
  const std::string png = Png(3, 1, 6, rows);
  const std::vector<unsigned char> bytes(png.begin(), png.end());
  uint64_t texels = 0;
  auto t = DecodeTexture("t", "rgba.png", &bytes, SceneLimits{}, &texels);
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_EQ(t->alpha.size(), 3u);
  EXPECT_FLOAT_EQ(t->alpha[0], 0.0f);
  EXPECT_FLOAT_EQ(t->alpha[1], 64 / 255.0f);
  EXPECT_FLOAT_EQ(t->alpha[2], 1.0f);
  // sRGB 200, 100, 50 decoded (IEC 61966-2-1): 0.577580, 0.127438, 0.031896.
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(t->texels[i].r, 0.577580f, 1e-5f) << i;
    EXPECT_NEAR(t->texels[i].g, 0.127438f, 1e-5f) << i;
    EXPECT_NEAR(t->texels[i].b, 0.031896f, 1e-5f) << i;
  }
}

TEST(TextureDecode, AHugeHeaderIsRefusedBeforeDecoding) {
  // 16384² RGBA8 with one row's worth of (zero) pixel data: the rest of the image is missing.
  const std::string png = Png(16384, 16384, 6, std::string(1 + 4 * 16384, '\0'));
  const std::vector<unsigned char> bytes(png.begin(), png.end());
  SceneLimits limits;
  limits.max_texture_pixels = 64ull << 20;
  uint64_t texels = 0;
  auto t = DecodeTexture("glTF images[0]", "bomb.png", &bytes, limits, &texels);
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(t.status().message().find("16384x16384 is over the limit of 67108864 texels"),
            std::string::npos)
      << t.status();
}

// An OpenEXR header whose dataWindow claims 60000 x 60000 texels: OpenEXR would allocate from
// it while opening (found by fuzz_texture: 2.2 GB for a 500-byte file); refused first. So are
// a side over 65536 and tiles so small that their offset table would be the bomb.
TEST(TextureDecode, AHugeExrHeaderIsRefusedBeforeOpenExrSeesIt) {
  std::string exr = *ReadFileBytes(WriteImage("small.exr", "openexr", 4, 4, 3));
  const std::string key("dataWindow\0box2i\0", 17);
  const size_t at = exr.find(key);
  ASSERT_NE(at, std::string::npos);
  auto with_box = [&](const std::string& file, size_t key_at, std::vector<int32_t> box) {
    std::string out = file;
    std::memcpy(out.data() + key_at + key.size() + 4, box.data(), 16);
    return std::vector<unsigned char>(out.begin(), out.end());
  };
  uint64_t texels = 0;
  const auto bytes = with_box(exr, at, {0, 0, 59999, 59999});
  auto t = DecodeTexture("t", "bomb.exr", &bytes, SceneLimits{}, &texels);
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(t.status().message().find("its OpenEXR header asks for 3600000000 texels"),
            std::string::npos)
      << t.status();
  const auto wide = with_box(exr, at, {0, 0, 70000, 0});
  auto w = DecodeTexture("t", "wide.exr", &wide, SceneLimits{}, &texels);
  EXPECT_NE(w.status().message().find("a side over 65536"), std::string::npos) << w.status();
  // A tiled file with 1 x 1 tiles over 4096 x 4096: 16 Mi tiles (a 128 MB offset table).
  std::string tiled = *ReadFileBytes(WriteImage("tiled.exr", "openexr", 32, 32, 3, 16));
  const std::string tkey("tiles\0tiledesc\0", 15);
  const size_t tat = tiled.find(tkey);
  ASSERT_NE(tat, std::string::npos);
  const uint32_t one[2] = {1, 1};
  std::memcpy(tiled.data() + tat + tkey.size() + 4, one, sizeof one);
  const auto tiles = with_box(tiled, tiled.find(key), {0, 0, 4095, 4095});
  auto tt = DecodeTexture("t", "tiles.exr", &tiles, SceneLimits{}, &texels);
  EXPECT_NE(tt.status().message().find("more than 2^20 tiles"), std::string::npos) << tt.status();
  // Cut inside its attributes: malformed, refused.
  const std::vector<unsigned char> cut(exr.begin(), exr.begin() + at + 5);
  auto c = DecodeTexture("t", "cut.exr", &cut, SceneLimits{}, &texels);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("malformed OpenEXR header"), std::string::npos) << c.status();
}

// Strips: a height that is not a multiple of the strip, and a tiled EXR whose tiles do not
// divide the image, decode to the same values as the image holds.
TEST(TextureDecode, StripsAndTilesDecodeEveryRow) {
  const std::string scan = WriteImage("scan.exr", "openexr", 5, 131, 3);
  const std::string tiled = WriteImage("tiled.exr", "openexr", 37, 45, 4, /*tile=*/16);
  for (const auto& [path, w, h] : {std::tuple{scan, 5, 131}, std::tuple{tiled, 37, 45}}) {
    uint64_t texels = 0;
    auto t = DecodeTexture("t", path, nullptr, SceneLimits{}, &texels);
    ASSERT_TRUE(t.ok()) << path << ": " << t.status();
    ASSERT_EQ(t->width, w);
    ASSERT_EQ(t->height, h);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 0; c < 3; ++c)
          ASSERT_FLOAT_EQ(t->texels[static_cast<size_t>(y) * w + x][c],
                          (x + 2 * y) / 1000.0f + c / 10.0f)
              << path << " (" << x << ", " << y << ") channel " << c;
  }
}

}  // namespace
}  // namespace rad::scene_internal
