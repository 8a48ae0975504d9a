// The as-built vs as-planned report on a hand-made plan: a matched wall's offset and angle, a
// wall in plain view never seen ("not built?"), walls behind the camera or behind other walls.
#include "bimslam/bench/deviations.h"

#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

namespace bimslam::bench {
namespace {

bim::Wall Straight(const std::string& id, double x0, double y0, double x1, double y1) {
  bim::Wall w;
  w.id = id;
  w.start = {x0, y0, 0.0};
  w.end = {x1, y1, 0.0};
  w.thickness = 0.1;
  const Eigen::Vector3d d = (w.end - w.start).normalized();
  w.normal = Eigen::Vector3d(-d.y(), d.x(), 0.0);  // left of start -> end
  return w;
}

bim::Model Plan() {
  bim::Model m;
  m.walls = {Straight("W1", 0, 0, 1.8, 0), Straight("W4", 2.2, 0, 4, 0), Straight("W2", 0, 5, 4, 5),
             Straight("W3", 1, -3, 3, -3)};
  return m;
}

// Standing at (2, 2) at eye height, looking along -y at W1 and W4 for 3 s (10 Hz).
StampedTrajectory LookingSouth() {
  Eigen::Matrix3d R;
  R.col(2) = Eigen::Vector3d(0, -1, 0);  // forward
  R.col(0) = Eigen::Vector3d(-1, 0, 0);  // right
  R.col(1) = Eigen::Vector3d(0, 0, -1);  // down
  StampedTrajectory t;
  for (int k = 0; k <= 30; ++k) t.push_back({k * 100'000'000LL, Pose(R, Eigen::Vector3d(2, 2, 1.5))});
  return t;
}

ViewModel View() {
  ViewModel v;
  v.half_fov_rad = 0.7;
  return v;
}

TEST(Deviations, FacesInViewAccumulateTheirSeconds) {
  const std::vector<double> s = FaceViewSeconds(Plan(), LookingSouth(), View());
  ASSERT_EQ(s.size(), 8u);
  // W1's and W4's +y faces: 30 intervals of 0.1 s; their back faces, W2 (behind) and W3 (behind
  // W1 and W4, only the 0.4 m gap between them in sight): nothing.
  EXPECT_NEAR(s[1], 3.0, 1e-9);
  EXPECT_NEAR(s[3], 3.0, 1e-9);
  EXPECT_EQ(s[0], 0.0);
  EXPECT_EQ(s[2], 0.0);
  EXPECT_EQ(s[4] + s[5], 0.0);
  EXPECT_EQ(s[6] + s[7], 0.0);
}

TEST(Deviations, MatchedWallsGiveTheirOffsetAndUnseenWallsInViewAreFlagged) {
  slam::Result result;
  // W1 as built: 5 cm proud of its planned +y face (y = 0.05) and turned by 2 degrees.
  const double angle = 2.0 * M_PI / 180.0;
  const Eigen::Vector3d n(-std::sin(angle), std::cos(angle), 0.0);
  slam::MapWall seen;
  seen.id = 7;
  seen.anchor_w = {0.9, 0.10, 1.0};
  seen.plane_w = Plane(n, -n.dot(seen.anchor_w));
  seen.along_min = -0.8;
  seen.along_max = 0.8;
  seen.z_min = 0.2;
  seen.z_max = 2.2;
  result.walls = {seen};
  slam::BimReport bim;
  bim.aligned = true;
  bim.alignment.accepted = true;
  bim.matches.push_back({7, "W1", 1, 0.05, 0.0, 0.1});
  bim.map_alignments = {Pose()};
  result.bim = bim;
  const std::vector<WallDeviation> d = Deviations(result, Plan(), LookingSouth(), View());
  ASSERT_EQ(d.size(), 4u);
  EXPECT_EQ(d[0].status, WallDeviation::Status::kMatched);
  EXPECT_EQ(d[0].face, 1);
  ASSERT_TRUE(d[0].offset_m && d[0].angle_deg);
  // The seen wall's centre is its anchor (the segment is symmetric about it): 0.10 - 0.05.
  EXPECT_NEAR(*d[0].offset_m, 0.05, 1e-9);
  EXPECT_NEAR(*d[0].angle_deg, 2.0, 1e-9);
  EXPECT_EQ(d[1].status, WallDeviation::Status::kNotBuilt);  // W4: 3 s in plain view, never seen
  EXPECT_NEAR(d[1].in_view_s, 3.0, 1e-9);
  EXPECT_EQ(d[2].status, WallDeviation::Status::kNotInView);  // W2, behind the camera
  EXPECT_EQ(d[3].status, WallDeviation::Status::kNotInView);  // W3, behind W1 and W4
  // Below the 2 s a detector needs to make a stable wall, W4 is not accused.
  StampedTrajectory brief = LookingSouth();
  brief.resize(15);
  EXPECT_EQ(Deviations(result, Plan(), brief, View())[1].status, WallDeviation::Status::kNotInView);
  // The report and the plan marks say the same.
  const std::string json = DeviationsJson(d);
  EXPECT_NE(json.find("\"not built?\""), std::string::npos);
  EXPECT_NE(json.find("\"offset_m\": 0.05"), std::string::npos) << json;
  const std::vector<bim::PlanMark> marks = DeviationMarks(d, Plan(), result);
  ASSERT_EQ(marks.size(), 2u);
  EXPECT_EQ(marks[0].text, "+5 cm");
  EXPECT_EQ(marks[1].text, "not built?");
  // bim_matches.json says the same of the match, and where the seen part of W1 lies: 1.6 m of
  // it about the anchor, turned 2 degrees with it, in the BIM frame (here the map's).
  const nlohmann::json matches = nlohmann::json::parse(BimMatchesJson(result, Plan(), {"W1", "W4"}));
  ASSERT_EQ(matches["matches"].size(), 1u);
  const nlohmann::json& m = matches["matches"][0];
  EXPECT_EQ(m["bim_wall"], "W1");
  EXPECT_NEAR(m["deviation"]["offset_m"].get<double>(), 0.05, 1e-9);
  const Eigen::Vector2d e0(m["seen_ends_bim"][0][0].get<double>(), m["seen_ends_bim"][0][1].get<double>());
  const Eigen::Vector2d e1(m["seen_ends_bim"][1][0].get<double>(), m["seen_ends_bim"][1][1].get<double>());
  EXPECT_NEAR((e1 - e0).norm(), 1.6, 1e-9);
  EXPECT_NEAR((0.5 * (e0 + e1) - Eigen::Vector2d(0.9, 0.10)).norm(), 0.0, 1e-9);
  EXPECT_NEAR(std::abs((e1 - e0).normalized().dot(n.head<2>())), 0.0, 1e-9);  // along the seen plane
  EXPECT_EQ(matches["init_walls"], nlohmann::json({"W1", "W4"}));
}

TEST(Deviations, AnUnmatchedMapWallOnAFaceMeansBuilt) {
  // W4 seen (2 cm off its +y face at y = 0.05) but matched to nothing, e.g. given to its
  // coplanar neighbour W1: built, as far as the map tells; not "not built?".
  slam::Result result;
  slam::MapWall seen;
  seen.id = 3;
  seen.anchor_w = {3.0, 0.07, 1.0};
  seen.plane_w = Plane(Eigen::Vector3d::UnitY(), -0.07);
  seen.along_min = -0.5;
  seen.along_max = 0.5;
  result.walls = {seen};
  slam::BimReport bim;
  bim.aligned = true;
  bim.map_alignments = {Pose()};
  result.bim = bim;
  const std::vector<WallDeviation> d = Deviations(result, Plan(), LookingSouth(), View());
  EXPECT_EQ(d[1].status, WallDeviation::Status::kSeen);
  ASSERT_TRUE(d[1].offset_m);
  EXPECT_NEAR(*d[1].offset_m, 0.02, 1e-9);
  EXPECT_EQ(d[0].status, WallDeviation::Status::kNotBuilt);  // W1 now has nothing on it
}

// A run in three maps, each started after a loss in a frame of its own: every map wall is placed
// in the BIM frame by its own map's alignment, and a match of a map whose alignment was never
// confirmed says nothing.
TEST(Deviations, EachMapsWallsArePlacedByThatMapsAlignment) {
  slam::Result result;
  // Map 1's frame is the BIM's shifted by 10 m along x and turned by 90 degrees about z:
  // p_map = T_map_bim * p_bim. W1 as built: 5 cm proud of its +y face (at y = 0.05), not turned.
  const Pose T_map_bim(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                       Eigen::Vector3d(10.0, 0.0, 0.0));
  slam::MapWall seen;
  seen.id = 8;
  const Eigen::Vector3d anchor_bim(0.9, 0.10, 1.0);
  seen.anchor_w = T_map_bim * anchor_bim;
  const Eigen::Vector3d n = T_map_bim.rotation() * Eigen::Vector3d::UnitY();
  seen.plane_w = Plane(n, -n.dot(seen.anchor_w));
  seen.along_min = -0.8;
  seen.along_max = 0.8;
  seen.z_min = 0.2;
  seen.z_max = 2.2;
  // Map 2 (never confirmed) has a wall on W4's face in the BIM frame's own coordinates, matched.
  slam::MapWall other;
  other.id = 9;
  other.anchor_w = {3.1, 0.0, 1.0};
  other.plane_w = Plane(Eigen::Vector3d::UnitY(), 0.0);
  other.along_min = -0.8;
  other.along_max = 0.8;
  result.walls = {seen, other};
  result.wall_maps = {1, 2};
  slam::BimReport bim;
  bim.aligned = false;  // the last map's alignment was not confirmed
  bim.matches = {{8, "W1", 1, 0.05, 0.0, 0.1}, {9, "W4", 1, 0.0, 0.0, 0.1}};
  bim.map_alignments = {Pose(), T_map_bim, std::nullopt};
  result.bim = bim;
  const std::vector<WallDeviation> d = Deviations(result, Plan(), LookingSouth(), View());
  ASSERT_EQ(d[0].status, WallDeviation::Status::kMatched);
  ASSERT_TRUE(d[0].offset_m && d[0].angle_deg);
  EXPECT_NEAR(*d[0].offset_m, 0.05, 1e-9);
  EXPECT_NEAR(*d[0].angle_deg, 0.0, 1e-6);
  EXPECT_EQ(d[1].status, WallDeviation::Status::kNotBuilt);  // map 2's wall is in no known BIM frame
  const std::optional<PlacedWall> placed = WallInBimFrame(result, 8);
  ASSERT_TRUE(placed);
  EXPECT_TRUE((placed->T_bim_map * seen.anchor_w).isApprox(anchor_bim, 1e-12));
  EXPECT_FALSE(WallInBimFrame(result, 9));
}

TEST(Deviations, WithoutAnAlignmentNothingIsMatched) {
  slam::Result result;
  result.bim = slam::BimReport{};
  const std::vector<WallDeviation> d = Deviations(result, Plan(), LookingSouth(), View());
  EXPECT_EQ(d[0].status, WallDeviation::Status::kNotBuilt);
}

}  // namespace
}  // namespace bimslam::bench
