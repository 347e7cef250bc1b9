#include "core/util/check.h"

#include <gtest/gtest.h>

namespace rad {
namespace {

TEST(Check, EvaluatesEachOperandOnce) {
  int calls = 0;
  auto next = [&] { return ++calls; };
  RAD_CHECK_EQ(next(), 1);
  EXPECT_EQ(calls, 1);
  RAD_CHECK_LT(next(), 3);  // 2 < 3; a second call would make it 3 < 3
  EXPECT_EQ(calls, 2);
  RAD_CHECK_GE(10, next());
  EXPECT_EQ(calls, 3);
  RAD_CHECK(next() == 4);
  EXPECT_EQ(calls, 4);
}

TEST(CheckDeathTest, PrintsTheValuesItCompared) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  // A second evaluation of next() would print "2 vs. 2".
  EXPECT_DEATH(
      {
        int calls = 0;
        auto next = [&] { return ++calls; };
        RAD_CHECK_EQ(next(), 2);
      },
      "next\\(\\) == 2 \\(1 vs\\. 2\\)");
}

}  // namespace
}  // namespace rad
