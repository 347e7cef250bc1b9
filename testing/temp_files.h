// Files for tests under the test's temporary directory. Header-only.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

namespace rad::testing {

// TempDir()/name, created.
inline std::string TestDir(const std::string& name) {
  const std::filesystem::path d = std::filesystem::path(::testing::TempDir()) / name;
  std::filesystem::create_directories(d);
  return d.string();
}

// Writes `text` to dir/name; returns the path.
inline std::string WriteTestFile(const std::string& dir, const std::string& name,
                                 const std::string& text) {
  const std::string path = (std::filesystem::path(dir) / name).string();
  std::ofstream(path) << text;
  return path;
}

}  // namespace rad::testing
