// io/text_scan.h's number parsing: whole tokens only, a leading '+', and
// reals too small for their type as the signed zero they round to (as
// strtod and VTK give them), reals too large refused.
#include "io/text_scan.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

namespace rve::io::detail {
namespace {

TEST(TextScan, RealsTooSmallAreSignedZeroTooLargeRefused) {
  double d = 7;
  EXPECT_TRUE(parse_double("1e-400", d));
  EXPECT_EQ(std::bit_cast<uint64_t>(d), 0u);
  EXPECT_TRUE(parse_double("-1e-400", d));
  EXPECT_TRUE(d == 0 && std::signbit(d));
  EXPECT_TRUE(parse_double("+2.5e-99999999999999999999", d));
  EXPECT_EQ(std::bit_cast<uint64_t>(d), 0u);
  EXPECT_TRUE(parse_double("4e-320", d));  // a subnormal keeps its value
  EXPECT_EQ(d, 4e-320);
  EXPECT_TRUE(parse_double("0.000e-999999999999999999999", d));
  EXPECT_EQ(d, 0.0);
  d = 7;
  EXPECT_FALSE(parse_double("1e400", d));
  EXPECT_FALSE(parse_double("-1e400", d));
  EXPECT_FALSE(parse_double("1e99999999999999999999", d));
  EXPECT_EQ(d, 7.0);  // untouched on a refusal
  EXPECT_FALSE(parse_double("1e-400x", d));
  EXPECT_FALSE(parse_double("1e-", d));
  EXPECT_FALSE(parse_double("+", d));
  EXPECT_FALSE(parse_double("+-1", d));
  EXPECT_FALSE(parse_double("", d));
  EXPECT_TRUE(parse_double("+1.5", d));
  EXPECT_EQ(d, 1.5);

  float f = 7;
  EXPECT_TRUE(parse_float("1e-46", f));
  EXPECT_EQ(std::bit_cast<uint32_t>(f), 0u);
  EXPECT_TRUE(parse_float("-1e-50", f));
  EXPECT_TRUE(f == 0 && std::signbit(f));
  EXPECT_TRUE(parse_float("1e-40", f));  // a subnormal
  EXPECT_EQ(f, 1e-40f);
  f = 7;
  EXPECT_FALSE(parse_float("1e39", f));
  EXPECT_FALSE(parse_float("-3.5e38", f));
  EXPECT_EQ(f, 7.0f);

  int64_t i = 7;
  EXPECT_FALSE(parse_int64("99999999999999999999", i));  // integers: out of range stays refused
  EXPECT_EQ(i, 7);
}

}  // namespace
}  // namespace rve::io::detail
