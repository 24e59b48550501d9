// The kinds' tables (core/schema.hpp) and their boxes (core/kind_box.hpp): slots in
// the list's order, defaults, typed reads and writes, and a box that keeps its kind.
#include <gtest/gtest.h>

#include "core/kind_box.hpp"
#include "core/schema.hpp"

namespace keyhole {
namespace {

const ParamSpec kList[] = {
    {"a", ParamType::number, "m", 0.0, 1.0, true, {0.25}, "a number"},
    {"M", ParamType::covariance, "–", 0.0, 0.0, false, {1, 2, 3, 4, 5, 6, 7, 8, 9}, "a matrix"},
    {"b", ParamType::number, "–", -1.0, 1.0, false, {-0.5}, "another number"},
};

TEST(Schema, SlotsFollowTheList) {
  EXPECT_EQ(param_slot(kList, 0), 0);
  EXPECT_EQ(param_slot(kList, 1), 1);
  EXPECT_EQ(param_slot(kList, 2), 10);  // a matrix takes nine
  EXPECT_EQ(param_index(kList, "b"), 2);
  EXPECT_EQ(param_index(kList, "c"), -1);
}

TEST(Schema, DefaultsAndTypedValues) {
  ParamValues v = param_defaults(kList);
  EXPECT_EQ(v.of, kList);
  EXPECT_EQ(param_number(v, kList, "a"), 0.25);
  EXPECT_EQ(param_number(v, kList, "b"), -0.5);
  const Mat3 M = param_matrix(v, kList, "M");
  EXPECT_EQ(M(0, 1), 2.0);  // row-major
  EXPECT_EQ(M(1, 0), 4.0);
  set_param(v, kList, "b", 0.75);
  set_param(v, kList, "M", Mat3(Mat3::Identity()));
  EXPECT_EQ(param_number(v, kList, "b"), 0.75);
  EXPECT_EQ(param_matrix(v, kList, "M"), Mat3::Identity());
  EXPECT_EQ(param_number(v, kList, "a"), 0.25);  // its neighbours untouched
  EXPECT_THROW(param_number(v, kList, "M"), std::invalid_argument);  // a matrix, not a number
  EXPECT_THROW(set_param(v, kList, "zz", 1.0), std::invalid_argument);
}

struct One {
  Mat3 m;
  double x;
};
struct Other {
  double y;
};

TEST(KindBox, HoldsItsKindAndCopiesIt) {
  KindBox<128> b;
  EXPECT_TRUE(b.empty());
  b.emplace(One{2.0 * Mat3::Identity(), 3.0});
  EXPECT_TRUE(b.holds<One>());
  EXPECT_FALSE(b.holds<Other>());
  KindBox<128> c = b;
  b.get<One>().x = 4.0;  // the copy is its own
  EXPECT_EQ(c.get<One>().x, 3.0);
  EXPECT_EQ(c.get<One>().m(1, 1), 2.0);
  c = KindBox<128>();
  EXPECT_TRUE(c.empty());
  c.emplace(Other{1.5});
  EXPECT_EQ(c.get<Other>().y, 1.5);
}

TEST(KindBoxDeathTest, AnotherKindsReadAborts) {
  KindBox<128> b;
  b.emplace(Other{1.0});
  EXPECT_DEATH((void)b.get<One>(), "");
}

}  // namespace
}  // namespace keyhole
