// Invariant checks that print the values involved (pbrt's CHECK_EQ style). For programmer
// errors only: expected failures (bad input) return absl::Status instead.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>

namespace rad::internal {
[[noreturn]] inline void CheckFailed(const char* file, int line, const std::string& what) {
  std::fprintf(stderr, "%s:%d: CHECK failed: %s\n", file, line, what.c_str());
  std::fflush(stderr);
  std::abort();
}
template <typename A, typename B>
std::string CheckMessage(const char* expr, const A& a, const B& b) {
  std::ostringstream s;
  s << expr << " (" << a << " vs. " << b << ")";
  return s.str();
}
// Evaluates each operand once (they may have side effects or be costly).
template <typename A, typename B, typename Op>
inline void CheckOp(const A& a, const B& b, Op op, const char* expr, const char* file, int line) {
  if (!op(a, b)) CheckFailed(file, line, CheckMessage(expr, a, b));
}
}  // namespace rad::internal

#define RAD_CHECK(cond) ((cond) ? (void)0 : ::rad::internal::CheckFailed(__FILE__, __LINE__, #cond))
#define RAD_CHECK_OP(a, op, b)                                                                  \
  ::rad::internal::CheckOp((a), (b),                                                            \
                           [](const auto& rad_x, const auto& rad_y) { return rad_x op rad_y; }, \
                           #a " " #op " " #b, __FILE__, __LINE__)
#define RAD_CHECK_EQ(a, b) RAD_CHECK_OP(a, ==, b)
#define RAD_CHECK_NE(a, b) RAD_CHECK_OP(a, !=, b)
#define RAD_CHECK_LT(a, b) RAD_CHECK_OP(a, <, b)
#define RAD_CHECK_LE(a, b) RAD_CHECK_OP(a, <=, b)
#define RAD_CHECK_GT(a, b) RAD_CHECK_OP(a, >, b)
#define RAD_CHECK_GE(a, b) RAD_CHECK_OP(a, >=, b)
