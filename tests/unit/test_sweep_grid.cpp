// The sweep's --grid values: split at commas outside brackets and quotes; the product's case order.
#include <gtest/gtest.h>

#include <stdexcept>

#include "runtime/sweep/sweep_grid.hpp"

using namespace spreadsim::sweep;

TEST(SweepGrid, PlainValuesSplitAtCommas) {
  const Grid g = parse_grid(" tool.roller.motion.omega = -250 rpm, -500 rpm ,-1000 rpm");
  EXPECT_EQ(g.key, "tool.roller.motion.omega");
  ASSERT_EQ(g.values.size(), 3u);
  EXPECT_EQ(g.values[0], "-250 rpm");
  EXPECT_EQ(g.values[1], "-500 rpm");
  EXPECT_EQ(g.values[2], "-1000 rpm");
}

TEST(SweepGrid, ArraysAndQuotedStringsAreOneValue) {
  const Grid g = parse_grid("numerics.gravity=[0, 0, -9.81],[0.0, 0, -4.9]");
  ASSERT_EQ(g.values.size(), 2u);
  EXPECT_EQ(g.values[0], "[0, 0, -9.81]");
  EXPECT_EQ(g.values[1], "[0.0, 0, -4.9]");
  const Grid q = parse_grid("scene.name=\"a, b\",'c,d',e");
  ASSERT_EQ(q.values.size(), 3u);
  EXPECT_EQ(q.values[0], "\"a, b\"");
  EXPECT_EQ(q.values[1], "'c,d'");
  EXPECT_EQ(q.values[2], "e");
  const Grid nested = parse_grid("k=[[1, 2], [3]],{a = 1, b = 2}");
  ASSERT_EQ(nested.values.size(), 2u);
  EXPECT_EQ(nested.values[1], "{a = 1, b = 2}");
}

TEST(SweepGrid, BadTextIsRefused) {
  for (const char* bad : {"no_equals", "=1,2", "k=1,,2", "k=1,", "k=[1, 2", "k=\"open, 2"})
    EXPECT_THROW(parse_grid(bad), std::invalid_argument) << bad;
}

TEST(SweepGrid, TheFirstGridVariesSlowest) {
  const std::vector<Grid> grids = {parse_grid("a=1,2"), parse_grid("b=x,y,z")};
  ASSERT_EQ(case_count(grids), 6u);
  EXPECT_EQ(case_indices(grids, 0), (std::vector<std::size_t>{0, 0}));
  EXPECT_EQ(case_indices(grids, 2), (std::vector<std::size_t>{0, 2}));
  EXPECT_EQ(case_indices(grids, 3), (std::vector<std::size_t>{1, 0}));
  EXPECT_EQ(case_indices(grids, 5), (std::vector<std::size_t>{1, 2}));
}
