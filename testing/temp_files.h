// Files for tests under the test's temporary directory. Header-only.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

namespace rad::testing {

// TempDir()/name/<the running test's suite.name>, created: each test case its own directory,
// since ctest runs the cases of one binary as parallel processes.
inline std::string TestDir(const std::string& name) {
  const ::testing::TestInfo* t = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string test = t ? std::string(t->test_suite_name()) + "." + t->name() : "global";
  const std::filesystem::path d = std::filesystem::path(::testing::TempDir()) / name / test;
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
