// The kinds' tables (core/schema.hpp) and their boxes (core/kind_box.hpp): slots in
// the list's order, defaults, typed reads and writes, and a box that keeps its kind.
#include <gtest/gtest.h>

#include <stdexcept>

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

// a list with a nested map between two numbers: the map's fields take the list's own
// slots, in order, and are named `map.field`
constexpr ParamSpec kInner[] = {
    {"a", ParamType::number, "m", 0, 1, false, {0.25}, "a"},
    {"b", ParamType::vec3, "m", -1, 1, false, {1, 2, 3}, "b"},
};
constexpr ParamSpec kOuter[] = {
    {"first", ParamType::number, "s", 0, 1, false, {0.5}, "first"},
    {.key = "m", .type = ParamType::map, .unit = "–", .lo = 0, .hi = 0, .lo_open = false, .def = {}, .doc = "m",
     .fields = kInner, .field_count = 2},
    {"last", ParamType::number, "s", 0, 1, false, {0.75}, "last"},
};

TEST(Schema, AMapsFieldsSitInTheListsSlots) {
  EXPECT_EQ(param_slots(kOuter[1]), 4);
  EXPECT_EQ(param_slot(kOuter, 2), 5);
  const ParamValues d = param_defaults(kOuter);
  EXPECT_EQ(param_number(d, kOuter, "first"), 0.5);
  EXPECT_EQ(param_number(d, kOuter, "m.a"), 0.25);
  EXPECT_EQ(param_vec3(d, kOuter, "m.b"), Vec3(1, 2, 3));
  EXPECT_EQ(param_number(d, kOuter, "last"), 0.75);
  EXPECT_EQ(d.v[1], 0.25);  // the map's first field, right after `first`
  int slot = -1;
  EXPECT_EQ(param_find(kOuter, "m.b", slot), &kInner[1]);
  EXPECT_EQ(slot, 2);
  EXPECT_EQ(param_find(kOuter, "m.c", slot), nullptr);
  EXPECT_EQ(param_find(kOuter, "first.a", slot), nullptr);  // a number has no fields
  EXPECT_THROW(param_number(d, kOuter, "m"), std::invalid_argument);  // a map is no number
  // written: per key, a map when any of its fields is
  ParamValues v = d;
  EXPECT_FALSE(param_written(v, kOuter, "m"));
  mark_written(v, kOuter, "m.b");
  EXPECT_TRUE(param_written(v, kOuter, "m.b"));
  EXPECT_TRUE(param_written(v, kOuter, "m"));
  EXPECT_FALSE(param_written(v, kOuter, "m.a"));
  EXPECT_FALSE(param_written(v, kOuter, "last"));
  set_param(v, kOuter, "m.a", 0.125);
  EXPECT_EQ(param_number(v, kOuter, "m.a"), 0.125);
  EXPECT_EQ(param_number(v, kOuter, "last"), 0.75);
}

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
