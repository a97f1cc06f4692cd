// "Did you mean": edit distances against hand-counted values, and which names are near
// enough to suggest.
#include <gtest/gtest.h>

#include "model/suggest.hpp"

namespace gradcomp {
namespace {

TEST(Suggest, EditDistanceCountsInsertionsDeletionsSubstitutionsAndSwaps) {
  EXPECT_EQ(EditDistance("", ""), 0u);
  EXPECT_EQ(EditDistance("abc", ""), 3u);
  EXPECT_EQ(EditDistance("kitten", "sitting"), 3u);      // 2 substitutions, 1 insertion
  EXPECT_EQ(EditDistance("--estimater", "--estimator"), 1u);
  EXPECT_EQ(EditDistance("stimulate", "simulate"), 1u);  // one deletion
  EXPECT_EQ(EditDistance("lsl", "lls"), 1u);             // neighbours swapped
  EXPECT_EQ(EditDistance("k", "K"), 0u);                 // letters without case
}

TEST(Suggest, NearestNamesOnlyPlausibleTypos) {
  const std::vector<std::string> commands = {"simulate", "calibrate", "compensate", "run", "rerun"};
  EXPECT_EQ(Nearest("stimulate", commands), "simulate");
  EXPECT_EQ(Nearest("calibrat", commands), "calibrate");
  EXPECT_EQ(Nearest("rn", commands), "run");
  EXPECT_EQ(Nearest("plot", commands), "");  // nothing near
  EXPECT_EQ(Nearest("", commands), "");
  EXPECT_EQ(Nearest("cal", commands), "calibrate");  // the prefix of one name
  EXPECT_EQ(Nearest("c", {"calibrate", "compensate"}), "");  // the prefix of two: no guess
  EXPECT_EQ(DidYouMean("--bound", {"--bounds", "--out"}), " (did you mean '--bounds'?)");
  EXPECT_EQ(DidYouMean("--zzz", {"--bounds", "--out"}), "");
}

}  // namespace
}  // namespace gradcomp
