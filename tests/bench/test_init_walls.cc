// The initial-alignment walls a person names from the plan and where they stand: the two
// perpendicular walls of the room around the start (WallsAroundStart).
#include <gtest/gtest.h>

#include <algorithm>

#include "bimslam/bench/runner.h"

namespace bimslam::bench {
namespace {

bim::Wall Wall(const std::string& id, Eigen::Vector2d a, Eigen::Vector2d b) {
  bim::Wall w;
  w.id = id;
  w.start = Eigen::Vector3d(a.x(), a.y(), 0.0);
  w.end = Eigen::Vector3d(b.x(), b.y(), 0.0);
  const Eigen::Vector2d d = (b - a).normalized();
  w.normal = Eigen::Vector3d(-d.y(), d.x(), 0.0);
  return w;
}

// A 4 m x 3 m room, and beyond its east wall the long wall and the south wall of the next room.
bim::Model TwoRooms() {
  bim::Model plan;
  plan.walls = {Wall("next", {6, -3}, {6, 6}), Wall("south", {0, 0}, {4, 0}), Wall("east", {4, 0}, {4, 3}),
                Wall("north", {4, 3}, {0, 3}), Wall("west", {0, 3}, {0, 0}),  Wall("next_south", {4, 0}, {6, 0})};
  return plan;
}

TEST(WallsAroundStart, NamesTwoPerpendicularWallsOfTheRoomTheWalkStartsIn) {
  const bim::Model plan = TwoRooms();
  // From the centre the long walls fill 106 degrees each, the short ones 74: every perpendicular
  // pair's smaller wall fills 74 degrees, and the plan's order decides.
  EXPECT_EQ(WallsAroundStart(plan, {2.0, 1.5, 1.4}), (std::vector<std::string>{"south", "east"}));
  // Near the west wall the west and the two long walls fill most of the view; the east one, far
  // away, the least: it is not named.
  const std::vector<std::string> near_west = WallsAroundStart(plan, {0.5, 1.5, 1.4});
  ASSERT_EQ(near_west.size(), 2u);
  EXPECT_NE(near_west[0], "east");
  EXPECT_NE(near_west[1], "east");
  // The next room's wall is never seen from inside this one; started there, it is named.
  EXPECT_EQ(std::count(near_west.begin(), near_west.end(), "next"), 0);
  const std::vector<std::string> in_next = WallsAroundStart(plan, {5.0, 1.5, 1.4});
  EXPECT_NE(std::find(in_next.begin(), in_next.end(), "next"), in_next.end());
}

TEST(WallsAroundStart, NoPerpendicularPairNoNames) {
  bim::Model plan;
  plan.walls = {Wall("a", {0, 0}, {4, 0}), Wall("b", {4, 3}, {0, 3})};
  EXPECT_TRUE(WallsAroundStart(plan, {2.0, 1.5, 1.4}).empty());
  EXPECT_TRUE(WallsAroundStart(bim::Model{}, {2.0, 1.5, 1.4}).empty());
}

}  // namespace
}  // namespace bimslam::bench
