// Map RMSE, wall-matching scores, PLY output and the overview figure on hand-made cases.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <open3d/geometry/PointCloud.h>
#include <open3d/io/PointCloudIO.h>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <random>
#include <set>
#include <tuple>

#include "bimslam/bench/map_eval.h"
#include "bimslam/bench/metrics.h"
#include "bimslam/bench/overview.h"
#include "bimslam/bench/point_cloud_io.h"
#include "bimslam/bench/runner.h"
#include "bimslam/bench/summary.h"
#include "bimslam/bench/wall_eval.h"
#include "bimslam/bim/perturb.h"
#include "bimslam/core/input_error.h"
#include "bimslam/scenes/builder.h"
#include "support/test_support.h"

namespace bimslam::bench {
namespace {

using Vec3 = Eigen::Vector3d;

bim::Wall MakeWall(const std::string& id, const Vec3& start, const Vec3& end, double thickness = 0.2,
                   double height = 3.0) {
  bim::Wall w;
  w.id = id;
  w.start = start;
  w.end = end;
  w.height = height;
  w.thickness = thickness;
  w.normal = bim::Wall::NormalFor(start, end);
  return w;
}

// A 4 m x 3 m wall along x with its faces at y = +-0.1.
bim::Model OneWallModel() {
  bim::Model m;
  m.walls.push_back(MakeWall("w0", {0, 0, 0}, {4, 0, 0}));
  return m;
}

// Map points scattered over the middle of face +1, `offset` in front of it.
std::vector<Vec3> PointsInFrontOfFace(double offset, size_t n, std::uint64_t seed = 7) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> x(0.5, 3.5), z(0.5, 2.5);
  std::vector<Vec3> points;
  for (size_t i = 0; i < n; ++i) points.emplace_back(x(rng), 0.1 + offset, z(rng));
  return points;
}

// One labelled quad a-b-c-d as two triangles.
scenes::Mesh Quad(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, SemanticClass semantic, int face) {
  scenes::Mesh m;
  m.label.semantic = semantic;
  m.label.face = static_cast<std::int8_t>(face);
  m.label.wall_index = semantic == SemanticClass::kWall ? 0 : -1;
  for (const Vec3* p : {&a, &b, &c, &d}) {
    m.positions.push_back(p->cast<float>());
    m.normals.push_back(Eigen::Vector3f::UnitX());
    m.uvs.push_back(Eigen::Vector2f::Zero());
  }
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

TEST(SampleBimWalls, BothFacesOnAGridWithOpeningsLeftOut) {
  bim::Model model = OneWallModel();
  SurfaceSampling sampling;
  sampling.spacing_m = 0.02;
  std::vector<Vec3> points = SampleBimWalls(model, sampling);
  ASSERT_EQ(points.size(), 2u * 200u * 150u);
  size_t front = 0;
  for (const Vec3& p : points) {
    EXPECT_NEAR(std::abs(p.y()), 0.1, 1e-12);
    EXPECT_TRUE(p.x() > 0.0 && p.x() < 4.0 && p.z() > 0.0 && p.z() < 3.0) << p.transpose();
    front += p.y() > 0.0;
  }
  EXPECT_EQ(front, points.size() / 2);
  // A 1 m x 2 m door from 1 m along: 50 x 100 cells per face are gone.
  model.walls[0].openings.push_back({"d", bim::OpeningKind::kDoor, 1.0, 1.0, 0.0, 2.0});
  points = SampleBimWalls(model, sampling);
  EXPECT_EQ(points.size(), 2u * (200u * 150u - 50u * 100u));
  for (const Vec3& p : points) EXPECT_FALSE(p.x() > 1.0 && p.x() < 2.0 && p.z() < 2.0) << p.transpose();
  EXPECT_EQ(SampleBimWalls(model, sampling), points);  // deterministic
}

TEST(SampleAsBuiltWalls, WallFacesOnlyWithoutGapsOrDoublesAtTriangleSeams) {
  scenes::Scene scene;
  // A 2 m x 2 m face in the plane x = 0: its diagonal runs through grid points exactly, and each
  // of them must be sampled once.
  scene.meshes.push_back(Quad({0, 0, 0}, {0, 2, 0}, {0, 2, 2}, {0, 0, 2}, SemanticClass::kWall, +1));
  scene.meshes.push_back(Quad({0.2, 0, 0}, {0.2, 0, 2}, {0.2, 2, 2}, {0.2, 2, 0}, SemanticClass::kWall, -1));
  scene.meshes.push_back(Quad({0, 0, 0}, {0.2, 0, 0}, {0.2, 0, 2}, {0, 0, 2}, SemanticClass::kWall, 0));  // an end
  scene.meshes.push_back(Quad({-1, -1, 0}, {3, -1, 0}, {3, 3, 0}, {-1, 3, 0}, SemanticClass::kFloor, 0));
  SurfaceSampling sampling;
  sampling.spacing_m = 0.1;
  const std::vector<Vec3> points = SampleAsBuiltWalls(scene, sampling);
  EXPECT_EQ(points.size(), 2u * 400u);
  std::set<std::tuple<long, long, long>> unique;
  for (const Vec3& p : points) {
    EXPECT_TRUE(std::abs(p.x()) < 1e-6 || std::abs(p.x() - 0.2) < 1e-6) << p.transpose();
    unique.insert({std::lround(p.x() * 1000), std::lround(p.y() * 1000), std::lround(p.z() * 1000)});
  }
  EXPECT_EQ(unique.size(), points.size());
  sampling.include_wall_edges = true;
  EXPECT_EQ(SampleAsBuiltWalls(scene, sampling).size(), 2u * 400u + 2u * 20u);
}

TEST(SampleAsBuiltWalls, AgreesWithTheBimForAWallBuiltExactlyAsPlanned) {
  bim::Model plan;
  plan.walls.push_back(MakeWall("a", {0, 0, 0}, {5, 0, 0}));
  plan.walls.push_back(MakeWall("b", {5, 0, 0}, {5, 4, 0}));
  plan.walls[0].openings.push_back({"d", bim::OpeningKind::kDoor, 1.0, 0.9, 0.0, 2.1});
  scenes::SceneOptions options;
  options.tolerance_offset_m = 0.0;
  options.tolerance_angle_rad = 0.0;
  options.clutter_density = 0.0;
  const scenes::Scene scene = scenes::BuildScene(plan, {}, options);
  SurfaceSampling sampling;
  sampling.spacing_m = 0.05;
  const std::vector<Vec3> built = SampleAsBuiltWalls(scene, sampling);
  const ReferenceCloud bim(SampleBimWalls(plan, sampling));
  ASSERT_GT(built.size(), 1000u);
  const MapError e = ComputeMapError(built, bim);
  // Same surfaces, two grids: no point is farther than half a grid diagonal from the other.
  EXPECT_LE(e.stats.max, 0.05 / std::sqrt(2.0) + 1e-6);
  EXPECT_EQ(e.inlier_fraction, 1.0);
  // Both scores at once, for a map 2 cm in front of wall a's face +1 and given in a shifted frame.
  std::vector<Vec3> map;
  const Pose T_world_map(Eigen::Quaterniond::Identity(), Vec3(0.0, 0.0, 1.0));
  for (double x = 0.2; x < 0.9; x += 0.1) map.emplace_back(x, 0.12, 0.5 - 1.0);
  const MapScores scores = ScoreMap(map, scene, T_world_map, sampling);
  EXPECT_EQ(scores.bim.points, map.size());
  EXPECT_GE(scores.bim.stats.min, 0.02 - 1e-6);
  EXPECT_LE(scores.bim.stats.max, std::sqrt(0.02 * 0.02 + 0.5 * 0.05 * 0.05) + 1e-6);
  EXPECT_GE(scores.as_built.stats.min, 0.02 - 1e-6);
  EXPECT_LE(scores.as_built.stats.max, std::sqrt(0.02 * 0.02 + 0.5 * 0.05 * 0.05) + 1e-6);
}

TEST(MapError, PointsOffAPlaneByAKnownDistance) {
  SurfaceSampling sampling;
  sampling.spacing_m = 0.01;
  const ReferenceCloud reference(SampleBimWalls(OneWallModel(), sampling));
  // On the face: no farther than half a grid diagonal.
  const MapError on = ComputeMapError(PointsInFrontOfFace(0.0, 2000), reference);
  EXPECT_EQ(on.points, 2000u);
  EXPECT_LE(on.stats.max, 0.01 / std::sqrt(2.0) + 1e-9);
  // 5 cm in front: 5 cm, plus at most what the sampling adds in quadrature.
  const MapError off = ComputeMapError(PointsInFrontOfFace(0.05, 2000), reference);
  const double bound = std::sqrt(0.05 * 0.05 + 0.5 * 0.01 * 0.01);
  EXPECT_GE(off.stats.min, 0.05 - 1e-9);
  EXPECT_LE(off.stats.max, bound + 1e-9);
  EXPECT_GE(off.stats.rmse, 0.05);
  EXPECT_LE(off.stats.rmse, bound);
  EXPECT_NEAR(off.stats.median, 0.05, 0.001);
  EXPECT_EQ(off.inliers, 2000u);
  EXPECT_EQ(off.inlier_fraction, 1.0);
}

TEST(MapError, AlignmentBringsAMapInItsOwnFrameOntoTheReference) {
  SurfaceSampling sampling;
  sampling.spacing_m = 0.01;
  const ReferenceCloud reference(SampleBimWalls(OneWallModel(), sampling));
  Pose::Vector6 xi;
  xi << 0.4, -1.2, 0.1, 0.05, -0.02, 0.8;
  const Pose T_map_reference = Pose::Exp(xi);
  std::vector<Vec3> map;
  for (const Vec3& p : PointsInFrontOfFace(0.05, 500)) map.push_back(T_map_reference * p);
  EXPECT_GT(ComputeMapError(map, reference).stats.rmse, 0.2);
  const MapError aligned = ComputeMapError(map, reference, T_map_reference.Inverse());
  EXPECT_GE(aligned.stats.min, 0.05 - 1e-9);
  EXPECT_LE(aligned.stats.max, std::sqrt(0.05 * 0.05 + 0.5 * 0.01 * 0.01) + 1e-9);
}

TEST(MapError, OnlyPointsWithinTheMaximumDistanceCount) {
  SurfaceSampling sampling;
  sampling.spacing_m = 0.01;
  const ReferenceCloud reference(SampleBimWalls(OneWallModel(), sampling));
  std::vector<Vec3> map = PointsInFrontOfFace(0.05, 300, 1);
  for (const Vec3& p : PointsInFrontOfFace(0.5, 100, 2)) map.push_back(p);  // clutter 50 cm out
  MapErrorOptions options;
  EXPECT_GT(ComputeMapError(map, reference, Pose(), options).stats.rmse, 0.2);
  options.max_distance_m = 0.2;
  ASSERT_TRUE(options.Validate().empty());
  const MapError e = ComputeMapError(map, reference, Pose(), options);
  EXPECT_EQ(e.points, 400u);
  EXPECT_EQ(e.inliers, 300u);
  EXPECT_DOUBLE_EQ(e.inlier_fraction, 0.75);
  EXPECT_NEAR(e.stats.rmse, 0.05, 0.001);
  EXPECT_EQ(e.stats.count, 300u);
  options.max_distance_m = -1.0;
  EXPECT_EQ(options.Validate().size(), 1u);
}

TEST(MapError, EmptyMapOrReferenceGivesNoStatistics) {
  const ReferenceCloud empty({});
  EXPECT_EQ(empty.size(), 0u);
  EXPECT_TRUE(std::isinf(empty.NearestDistance(Vec3::Zero())));
  const MapError none = ComputeMapError(PointsInFrontOfFace(0.0, 10), empty);
  EXPECT_FALSE(none.valid());
  EXPECT_EQ(none.inlier_fraction, 0.0);
  const ReferenceCloud reference(SampleBimWalls(OneWallModel()));
  const MapError no_map = ComputeMapError({}, reference);
  EXPECT_FALSE(no_map.valid());
  EXPECT_EQ(no_map.points, 0u);
  SurfaceSampling bad;
  bad.spacing_m = 0.0;
  EXPECT_EQ(bad.Validate().size(), 1u);
}

// Walls 0 and 1 in one line (their +1 faces coplanar), wall 2 parallel 4 m away, wall 3 across.
bim::Model FourWalls() {
  bim::Model m;
  m.walls.push_back(MakeWall("w0", {0, 0, 0}, {5, 0, 0}));
  m.walls.push_back(MakeWall("w1", {5, 0, 0}, {10, 0, 0}));
  m.walls.push_back(MakeWall("w2", {0, 4, 0}, {5, 4, 0}));
  m.walls.push_back(MakeWall("w3", {0, 0, 0}, {0, 4, 0}));
  return m;
}

// A record with its strict truth only (the plane truth unset: the strict one stands for it).
WallMatchRecord Record(const std::string& id, std::optional<size_t> truth, int truth_face,
                       std::optional<size_t> predicted, int predicted_face) {
  WallMatchRecord r;
  r.detected_id = id;
  r.truth_wall = truth;
  r.truth_face = truth_face;
  r.predicted_wall = predicted;
  r.predicted_face = predicted_face;
  return r;
}

TEST(WallMatching, PrecisionCoplanarPrecisionAndMatchRateOfAHandMadeCase) {
  const bim::Model plan = FourWalls();
  const std::vector<WallMatchRecord> records = {
      Record("A", 0, +1, 0, +1),            // right
      Record("B", 0, +1, 1, +1),            // the coplanar neighbour
      Record("C", 0, +1, 2, +1),            // a parallel wall 4 m away
      Record("D", 3, -1, std::nullopt, 0),  // not matched
      Record("E", std::nullopt, 0, 3, +1),  // matched, but no BIM wall is there
      Record("F", 1, +1, 1, -1),            // the right wall's other face
  };
  const WallMatchingResult r = ScoreWallMatching(records, plan);
  EXPECT_EQ(r.detected, 6u);
  EXPECT_EQ(r.matched, 5u);
  EXPECT_EQ(r.correct, 1u);
  EXPECT_EQ(r.correct_coplanar, 2u);
  EXPECT_EQ(r.matched_not_a_wall, 1u);  // E
  EXPECT_EQ(r.matched_spread, 0u);
  ASSERT_TRUE(r.precision && r.precision_coplanar && r.match_rate);
  EXPECT_DOUBLE_EQ(*r.precision, 0.2);
  EXPECT_DOUBLE_EQ(*r.precision_coplanar, 0.4);
  EXPECT_DOUBLE_EQ(*r.match_rate, 5.0 / 6.0);
  ASSERT_EQ(r.walls.size(), 6u);
  const std::vector<std::tuple<bool, bool, bool>> expected = {{true, true, true},   {true, false, true},
                                                              {true, false, false}, {false, false, false},
                                                              {true, false, false}, {true, false, false}};
  for (size_t i = 0; i < records.size(); ++i) {
    EXPECT_EQ(r.walls[i].record.detected_id, records[i].detected_id);
    EXPECT_EQ(std::make_tuple(r.walls[i].matched, r.walls[i].correct, r.walls[i].correct_coplanar), expected[i])
        << records[i].detected_id;
  }
}

TEST(WallMatching, UnknownTrueFaceAcceptsEitherFaceOfTheRightWall) {
  const WallMatchingResult r = ScoreWallMatching({Record("A", 2, 0, 2, -1)}, FourWalls());
  EXPECT_EQ(r.correct, 1u);
  EXPECT_EQ(r.correct_coplanar, 1u);
}

TEST(WallMatching, NothingDetectedOrNothingMatchedLeavesTheRatiosUndefined) {
  const WallMatchingResult none = ScoreWallMatching({}, FourWalls());
  EXPECT_FALSE(none.precision);
  EXPECT_FALSE(none.match_rate);
  const WallMatchingResult unmatched = ScoreWallMatching({Record("A", 0, 1, std::nullopt, 0)}, FourWalls());
  EXPECT_FALSE(unmatched.precision);
  EXPECT_FALSE(unmatched.precision_coplanar);
  ASSERT_TRUE(unmatched.match_rate);
  EXPECT_EQ(*unmatched.match_rate, 0.0);
}

TEST(WallMatching, CoplanarWithinTheAngleAndDistanceTolerances) {
  const bim::Model plan = FourWalls();
  const bim::Wall& w0 = plan.walls[0];
  const double deg = 3.14159265358979323846 / 180.0;
  EXPECT_TRUE(FacesCoplanar(w0, +1, plan.walls[1], +1));
  EXPECT_TRUE(FacesCoplanar(w0, -1, plan.walls[1], -1));
  EXPECT_FALSE(FacesCoplanar(w0, +1, plan.walls[1], -1));  // opposite orientation
  EXPECT_FALSE(FacesCoplanar(w0, +1, plan.walls[2], +1));  // parallel, 4 m apart
  EXPECT_FALSE(FacesCoplanar(w0, +1, plan.walls[3], +1));  // perpendicular
  // A neighbour moved by construction tolerances still counts, a different wall line does not.
  EXPECT_TRUE(FacesCoplanar(w0, +1, bim::Moved(plan.walls[1], 0.03, 0.0), +1));
  EXPECT_FALSE(FacesCoplanar(w0, +1, bim::Moved(plan.walls[1], 0.08, 0.0), +1));
  EXPECT_TRUE(FacesCoplanar(w0, +1, bim::Moved(plan.walls[1], 0.0, 0.3 * deg), +1));
  EXPECT_FALSE(FacesCoplanar(w0, +1, bim::Moved(plan.walls[1], 0.0, 2.0 * deg), +1));
  CoplanarTolerance loose;
  loose.angle_rad = 3.0 * deg;
  loose.distance_m = 0.2;
  EXPECT_TRUE(FacesCoplanar(w0, +1, bim::Moved(plan.walls[1], 0.0, 2.0 * deg), +1, loose));
  loose.distance_m = -1.0;
  EXPECT_EQ(loose.Validate().size(), 1u);
}

TEST(WallLabelVotes, MajorityOfTheWallPixels) {
  WallLabelVotes votes;
  votes.Add(2, +1, 70);
  votes.Add(-1, 0, 30);
  ASSERT_TRUE(votes.Majority());
  EXPECT_EQ(*votes.Majority(), std::make_pair(size_t{2}, +1));
  EXPECT_EQ(votes.total(), 100u);
  WallLabelVotes clutter;
  clutter.Add(-1, 0, 60);
  clutter.Add(2, +1, 40);
  EXPECT_FALSE(clutter.Majority());  // mostly not a BIM wall
  WallLabelVotes split;
  split.Add(1, +1, 40);
  split.Add(2, +1, 35);
  split.Add(3, -1, 25);
  EXPECT_FALSE(split.Majority(0.5));
  EXPECT_EQ(*split.Majority(0.3), std::make_pair(size_t{1}, +1));
  EXPECT_FALSE(WallLabelVotes().Majority());
}

TEST(WallLabelVotes, APlaneSplitBetweenCollinearWallsHoldsItsPixelsTogether) {
  // A map wall merged across a door: 45 % of its pixels on w0, 40 % on the collinear w1, 15 % on
  // the door. No one face holds half, so it has no strict truth; its plane is w0's and w1's.
  const bim::Model plan = FourWalls();
  WallLabelVotes merged;
  merged.Add(0, +1, 45);
  merged.Add(1, +1, 40);
  merged.Add(-1, 0, 15);
  EXPECT_FALSE(merged.Majority(0.5));
  ASSERT_TRUE(merged.CoplanarMajority(plan, 0.5));
  EXPECT_EQ(*merged.CoplanarMajority(plan, 0.5), std::make_pair(size_t{0}, +1));
  // Split between walls that are not coplanar (w0 and the parallel w2), there is no plane.
  WallLabelVotes apart;
  apart.Add(0, +1, 45);
  apart.Add(2, +1, 40);
  apart.Add(-1, 0, 15);
  EXPECT_FALSE(apart.CoplanarMajority(plan, 0.5));
  // Matched to w1: wrong by the strict measure, right by the plane.
  WallMatchRecord record = Record("M", std::nullopt, 0, 1, +1);
  record.plane_wall = 0;
  record.plane_face = +1;
  const WallMatchingResult r = ScoreWallMatching({record}, plan);
  EXPECT_EQ(r.correct, 0u);
  EXPECT_EQ(r.correct_coplanar, 1u);
  EXPECT_EQ(r.matched_spread, 1u);  // counted apart: no strict truth, on a plane
  EXPECT_EQ(r.matched_not_a_wall, 0u);
  // Matched to the parallel w2: wrong by both.
  record.predicted_wall = 2;
  EXPECT_EQ(ScoreWallMatching({record}, plan).correct_coplanar, 0u);
}

std::vector<Vec3> SomePoints() { return {{0.0, 0.0, 0.0}, {1.5, -2.25, 3.125}, {-0.001, 1e3, 0.3}}; }

TEST(PointCloudPly, BinaryAndAsciiReadBackByOpen3d) {
  bimslam::testing::TempDir dir;
  const std::vector<Vec3> points = SomePoints();
  const std::vector<Rgb8> colours = {{255, 0, 0}, {0, 128, 0}, {1, 2, 3}};
  for (const PlyEncoding encoding : {PlyEncoding::kBinaryLittleEndian, PlyEncoding::kAscii}) {
    for (const bool coloured : {false, true}) {
      const std::string path = dir.File("cloud.ply");
      WritePointCloudPly(path, points, coloured ? colours : std::vector<Rgb8>{}, encoding);
      EXPECT_EQ(
          bimslam::testing::ReadText(path).rfind(
              encoding == PlyEncoding::kAscii ? "ply\nformat ascii 1.0\n" : "ply\nformat binary_little_endian 1.0\n",
              0),
          0u);
      open3d::geometry::PointCloud cloud;
      ASSERT_TRUE(open3d::io::ReadPointCloud(path, cloud));
      ASSERT_EQ(cloud.points_.size(), points.size());
      for (size_t i = 0; i < points.size(); ++i) {
        EXPECT_TRUE(cloud.points_[i].isApprox(points[i].cast<float>().cast<double>(), 1e-12) || points[i].isZero())
            << cloud.points_[i].transpose();
      }
      EXPECT_TRUE(cloud.points_[0].isZero());
      ASSERT_EQ(cloud.HasColors(), coloured);
      if (coloured) {
        EXPECT_NEAR(cloud.colors_[1].y() * 255.0, 128.0, 1e-9);
        EXPECT_NEAR(cloud.colors_[2].z() * 255.0, 3.0, 1e-9);
      }
    }
  }
}

TEST(PointCloudPly, AFailedWriteNamesThePathAndLeavesNothing) {
  bimslam::testing::TempDir dir;
  const std::string path = dir.File("missing/folder/map.ply");
  EXPECT_THROW(WritePointCloudPly(path, SomePoints()), InputError);
  EXPECT_FALSE(std::filesystem::exists(path));
  // An empty cloud is a valid file.
  WritePointCloudPly(dir.File("empty.ply"), {});
  EXPECT_NE(bimslam::testing::ReadText(dir.File("empty.ply")).find("element vertex 0\n"), std::string::npos);
}

// How many pixels are within `tolerance` of the colour in every channel.
size_t CountNear(const Image<Rgb8>& image, const Rgb8& c, int tolerance) {
  size_t n = 0;
  for (int v = 0; v < image.height(); ++v) {
    for (int u = 0; u < image.width(); ++u) {
      const Rgb8& p = image(u, v);
      n += std::abs(p.r - c.r) <= tolerance && std::abs(p.g - c.g) <= tolerance && std::abs(p.b - c.b) <= tolerance;
    }
  }
  return n;
}

TEST(Overview, ShowsTheTrajectoriesOverTheSceneAndIsWrittenAsPng) {
  scenes::Scene scene;
  scene.meshes.push_back(Quad({-1, -1, 0}, {5, -1, 0}, {5, 3, 0}, {-1, 3, 0}, SemanticClass::kFloor, 0));
  scene.meshes.push_back(Quad({0, 0.1, 0}, {4, 0.1, 0}, {4, 0.1, 3}, {0, 0.1, 3}, SemanticClass::kWall, +1));
  scene.meshes.push_back(Quad({0, 0, 3}, {4, 0, 3}, {4, 2, 3}, {0, 2, 3}, SemanticClass::kCeiling, 0));
  const bim::Model bim = OneWallModel();
  OverviewContent content;
  content.scene = &scene;
  content.bim = &bim;
  content.title = "test";
  content.map_points = PointsInFrontOfFace(0.0, 200);
  const Rgb8 green{0, 160, 0}, red{220, 30, 30};
  OverviewPath truth{{}, green, "ground truth"}, estimate{{}, red, "estimate"};
  for (int i = 0; i <= 50; ++i) {
    const double s = i / 50.0;
    truth.points.emplace_back(4.0 * s, 1.5 + 0.5 * std::sin(6 * s), 1.5);
    estimate.points.emplace_back(4.0 * s, 1.8 + 0.5 * std::sin(6 * s), 1.5);
  }
  content.paths = {truth, estimate};
  OverviewOptions options;
  options.width = 320;
  options.height = 240;
  ASSERT_TRUE(options.Validate().empty());
  const Image<Rgb8> image = RenderOverview(content, options);
  ASSERT_EQ(image.width(), 320);
  ASSERT_EQ(image.height(), 240);
  EXPECT_GT(CountNear(image, green, 40), 50u);
  EXPECT_GT(CountNear(image, red, 40), 50u);
  EXPECT_GT(CountNear(image, {255, 255, 255}, 0), 1000u);                 // background
  EXPECT_LT(CountNear(image, {255, 255, 255}, 0), 320u * 240u * 9 / 10);  // the scene is in view

  bimslam::testing::TempDir dir;
  WriteOverview(content, dir.File("overview.png"), options);
  const cv::Mat png = cv::imread(dir.File("overview.png"), cv::IMREAD_COLOR);
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.cols, 320);
  EXPECT_EQ(png.rows, 240);
  cv::Scalar mean, stddev;
  cv::meanStdDev(png, mean, stddev);
  EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 10.0);
}

TEST(Overview, DrawsWithNothingButAPath) {
  OverviewContent content;
  content.paths = {{{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}}, {0, 0, 255}, "path"}};
  OverviewOptions options;
  options.width = 160;
  options.height = 120;
  options.supersample = 1;
  const Image<Rgb8> image = RenderOverview(content, options);
  EXPECT_GT(CountNear(image, {0, 0, 255}, 30), 20u);
  options.supersample = 0;
  EXPECT_EQ(options.Validate().size(), 1u);
}

TEST(ScoreLoops, ALoopOffTheTruthByMoreThanTheBoundsIsFalse) {
  // The truth: the camera 2 m along x at t = 1 s from where it was at t = 0, turned 10 degrees.
  const Pose T_w_0;
  const Pose T_w_1(Eigen::AngleAxisd(10.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix(),
                   Eigen::Vector3d(2.0, 0.0, 0.0));
  const StampedTrajectory truth = {{0, T_w_0}, {1'000'000'000, T_w_1}};
  slam::LoopReport report;
  report.detected = 5;
  report.verified = 3;
  report.accepted = 3;
  const Pose T_0_1 = T_w_0.Inverse() * T_w_1;
  slam::LoopRecord near, far, turned, untimed;
  near.t_ns = far.t_ns = turned.t_ns = 1'000'000'000;
  near.T_loop_current = T_0_1 * Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.29, 0.0, 0.0));
  far.T_loop_current = T_0_1 * Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.0, 0.31, 0.0));
  turned.T_loop_current =
      T_0_1 *
      Pose(Eigen::AngleAxisd(5.1 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix(), Eigen::Vector3d::Zero());
  untimed.t_ns = 500'000'000;  // no truth at that time: not judged
  report.loops = {near, far, turned, untimed};
  report.refused = {far};
  const LoopScore score = ScoreLoops(report, truth);
  EXPECT_EQ(score.detected, 5);
  EXPECT_EQ(score.accepted, 3);
  ASSERT_EQ(score.loops.size(), 4u);
  EXPECT_TRUE(score.loops[0].correct);
  EXPECT_NEAR(*score.loops[0].error_m, 0.29, 1e-9);
  EXPECT_FALSE(score.loops[1].correct);
  EXPECT_FALSE(score.loops[2].correct);
  EXPECT_NEAR(*score.loops[2].error_deg, 5.1, 1e-9);
  EXPECT_FALSE(score.loops[3].error_m.has_value());
  EXPECT_EQ(score.correct, 1);
  EXPECT_EQ(score.false_loops, 2);
  EXPECT_NEAR(*score.Precision(), 1.0 / 3.0, 1e-12);
  EXPECT_EQ(score.refused_false, 1);
  EXPECT_EQ(score.refused_correct, 0);
}

TEST(MetricsJson, NullWhereAModeHasNoValueAndEveryValueWhereItHas) {
  RunResult peer;
  peer.scenario = "s";
  peer.mode = "opencv-odometry";
  peer.frames = 10;
  peer.tracked_fraction = 1.0;
  peer.ate_rmse_m = 0.1;
  peer.fps = 30.0;
  const nlohmann::json p = nlohmann::json::parse(MetricsJson(peer));
  for (const char* key : {"ate_bim_frame_rmse_m", "map_rmse_m", "dense_map_rmse_m", "rpe_m_per_m", "wall_detection",
                          "map_wall_planes", "maps", "ate_within_maps_rmse_m", "loops"}) {
    EXPECT_TRUE(p.at(key).is_null()) << key;
  }
  for (const char* key : {"bim", "as_built", "dense_bim", "dense_as_built", "dense_keyframes"}) {
    EXPECT_TRUE(p.at("map").at(key).is_null()) << key;
  }
  for (const char* key : {"precision", "precision_coplanar", "match_rate", "matched", "correct", "matched_spread",
                          "matched_not_a_wall", "walls"}) {
    EXPECT_TRUE(p.at("wall_matching").at(key).is_null()) << key;
  }
  for (const char* key :
       {"align_ms", "match_ms_mean", "relabel_ms_mean", "opt_ms_mean", "opt_calls", "local_ba_refused"}) {
    EXPECT_TRUE(p.at("runtime").at(key).is_null()) << key;
  }
  EXPECT_EQ(p.at("runtime").at("fps").get<double>(), 30.0);
  EXPECT_EQ(p.at("ate_rmse_m").get<double>(), 0.1);
  EXPECT_FALSE(p.at("failed").get<bool>());

  // What a SLAM mode fills.
  const bim::Model plan = FourWalls();
  RunResult slam = peer;
  slam.mode = "bim";
  slam.ate_bim_frame_rmse_m = 0.2;
  SurfaceSampling sampling;
  sampling.spacing_m = 0.01;
  slam.map_error_bim =
      ComputeMapError(PointsInFrontOfFace(0.05, 100), ReferenceCloud(SampleBimWalls(OneWallModel(), sampling)));
  slam.map_error_as_built = MapError{};  // an empty map: counts, no statistics
  slam.wall_matching = ScoreWallMatching({Record("7", 0, +1, 1, +1), Record("8", 2, -1, std::nullopt, 0)}, plan);
  slam.runtime.align_ms = 0.2;
  slam.runtime.match_ms_mean = 0.05;
  slam.runtime.relabel_ms_mean = 0.003;
  slam.runtime.opt_ms_mean = 40.0;
  slam.runtime.opt_calls = 12;
  slam.runtime.local_ba_refused = 1;
  slam.dense_error_bim =
      ComputeMapError(PointsInFrontOfFace(0.02, 50), ReferenceCloud(SampleBimWalls(OneWallModel(), sampling)));
  slam.dense_keyframes = 3;
  WallDetectionResult detection;
  detection.frames = 2;
  detection.detections = 4;
  detection.true_positives = 3;
  detection.wrong_plane = 1;
  detection.faces_in_view = 5;
  detection.faces_found = 2;
  detection.precision = 0.75;
  detection.recall = 0.4;
  slam.wall_detection = detection;
  slam.detection_tolerance = DetectionTolerance{};
  MapWallPlaneErrors planes;
  planes.walls = 3;
  planes.unlabelled = 1;
  planes.scored = {{7, {1, -1}, {{2, 80}, {-10, 20}}, 0.8, 5, 1.2, true, 1.0, 0.02},
                   {8, {0, +1}, {{1, 3}}, 1.0, 1, 0.5, false, 3.0, 0.04}};
  planes.unlabelled_walls = {{9, "furniture", 4, 1.1, true, {{-10, 9}, {1, 3}}}};
  planes.angle_deg = Statistics({1.0, 3.0});
  planes.offset_m = Statistics({0.02, 0.04});
  planes.stable_angle_deg = Statistics({1.0});
  planes.stable_offset_m = Statistics({0.02});
  slam.map_wall_planes = planes;
  slam.ate_per_map = {{0.0, 1.0, 10, 0.01}, {2.0, 3.0, 30, 0.02}};
  slam.ate_within_maps_rmse_m = WithinMapsRmse(slam.ate_per_map);
  const nlohmann::json j = nlohmann::json::parse(MetricsJson(slam, &plan));
  EXPECT_DOUBLE_EQ(j.at("dense_map_rmse_m").get<double>(), slam.dense_error_bim->stats.rmse);
  ASSERT_EQ(j.at("maps").size(), 2u);
  EXPECT_EQ(j.at("maps")[1].at("poses").get<size_t>(), 30u);
  EXPECT_EQ(j.at("maps")[1].at("start_s").get<double>(), 2.0);
  EXPECT_NEAR(j.at("ate_within_maps_rmse_m").get<double>(), 0.018028, 1e-6);
  EXPECT_EQ(j.at("map").at("dense_bim").at("points").get<size_t>(), 50u);
  EXPECT_TRUE(j.at("map").at("dense_as_built").is_null());
  EXPECT_EQ(j.at("map").at("dense_keyframes").get<size_t>(), 3u);
  const nlohmann::json& d = j.at("wall_detection");
  EXPECT_EQ(d.at("precision").get<double>(), 0.75);
  EXPECT_EQ(d.at("recall").get<double>(), 0.4);
  EXPECT_EQ(d.at("false_positives").at("wrong_plane").get<size_t>(), 1u);
  EXPECT_EQ(d.at("false_positives").at("not_a_wall").get<size_t>(), 0u);
  EXPECT_EQ(d.at("faces_in_view").get<size_t>(), 5u);
  EXPECT_EQ(d.at("tolerance").at("min_face_pixels").get<size_t>(), 600u);
  const nlohmann::json& mp = j.at("map_wall_planes");
  EXPECT_EQ(mp.at("scored").get<size_t>(), 2u);
  EXPECT_EQ(mp.at("unlabelled").get<size_t>(), 1u);
  EXPECT_EQ(mp.at("angle_deg").at("mean").get<double>(), 2.0);
  EXPECT_EQ(mp.at("offset_m").at("max").get<double>(), 0.04);
  EXPECT_EQ(mp.at("stable").get<size_t>(), 1u);
  EXPECT_EQ(mp.at("stable_angle_deg").at("max").get<double>(), 1.0);
  EXPECT_FALSE(mp.at("per_wall")[1].at("stable").get<bool>());
  // Votes as shares by label, largest first: 80 % wall w1 face -1, 20 % furniture (key -2 - 8).
  const nlohmann::json& votes = mp.at("per_wall")[0].at("votes");
  ASSERT_EQ(votes.size(), 2u);
  EXPECT_EQ(votes[0].at("label"), "w1/-1");
  EXPECT_DOUBLE_EQ(votes[0].at("share").get<double>(), 0.8);
  EXPECT_EQ(votes[1].at("label"), "furniture");
  EXPECT_EQ(mp.at("unlabelled_walls")[0].at("label"), "furniture");
  EXPECT_EQ(mp.at("unlabelled_walls")[0].at("votes")[1].at("label"), "w0/+1");
  EXPECT_EQ(mp.at("per_wall")[0].at("wall_id"), "w1");
  EXPECT_EQ(mp.at("per_wall")[0].at("face").get<int>(), -1);
  EXPECT_EQ(j.at("ate_bim_frame_rmse_m").get<double>(), 0.2);
  EXPECT_DOUBLE_EQ(j.at("map_rmse_m").get<double>(), slam.map_error_bim->stats.rmse);
  EXPECT_EQ(j.at("map").at("bim").at("points").get<size_t>(), 100u);
  EXPECT_TRUE(j.at("map").at("as_built").at("rmse_m").is_null());
  const nlohmann::json& w = j.at("wall_matching");
  EXPECT_EQ(w.at("precision").get<double>(), 0.0);
  EXPECT_EQ(w.at("precision_coplanar").get<double>(), 1.0);
  EXPECT_EQ(w.at("match_rate").get<double>(), 0.5);
  EXPECT_EQ(w.at("matched").get<size_t>(), 1u);
  EXPECT_EQ(w.at("matched_spread").get<size_t>(), 0u);
  EXPECT_EQ(w.at("matched_not_a_wall").get<size_t>(), 0u);
  ASSERT_EQ(w.at("walls").size(), 2u);
  EXPECT_EQ(w.at("walls")[0].at("truth_wall_id"), "w0");
  EXPECT_EQ(w.at("walls")[0].at("predicted_wall_id"), "w1");
  EXPECT_TRUE(w.at("walls")[1].at("predicted_wall").is_null());
  EXPECT_EQ(j.at("runtime").at("opt_calls").get<size_t>(), 12u);
  EXPECT_EQ(j.at("runtime").at("local_ba_refused").get<size_t>(), 1u);
  EXPECT_EQ(j.at("runtime").at("match_ms_mean").get<double>(), 0.05);
  EXPECT_EQ(j.at("runtime").at("relabel_ms_mean").get<double>(), 0.003);

  // summary.csv carries them too; empty cells where a run has none.
  bimslam::testing::TempDir dir;
  WriteSummary({peer, slam}, dir.path().string());
  const std::string csv = bimslam::testing::ReadText(dir.File("summary.csv"));
  EXPECT_NE(csv.find("scenario,mode,seed,frames,tracked_fraction,ate_rmse_m,rpe_m_per_m,fps,ate_bim_frame_rmse_m,"
                     "map_rmse_m,wall_precision,wall_precision_coplanar,wall_match_rate,map_rmse_as_built_m,"
                     "dense_map_rmse_m,dense_map_rmse_as_built_m,dense_keyframes,detection_precision,detection_recall,"
                     "detections,detection_true_positives,detection_not_a_wall,detection_wrong_plane,faces_in_view,"
                     "faces_found,map_walls,map_walls_scored,map_wall_angle_deg_mean,map_wall_angle_deg_median,"
                     "map_wall_angle_deg_max,map_wall_offset_m_mean,map_wall_offset_m_median,map_wall_offset_m_max,"
                     "map_walls_stable,map_wall_stable_angle_deg_mean,map_wall_stable_angle_deg_median,"
                     "map_wall_stable_angle_deg_max,map_wall_stable_offset_m_mean,map_wall_stable_offset_m_median,"
                     "map_wall_stable_offset_m_max,extract_ms_mean,track_ms_mean,segment_ms_mean,detect_ms_mean,"
                     "local_ba_ms_mean,opt_ms_mean,"
                     "opt_calls,match_ms_mean,relabel_ms_mean,align_ms,maps,ate_within_maps_rmse_m,loops_detected,"
                     "loops_verified,loops_accepted,loops_false,loop_query_ms_mean,loop_pose_graph_ms_mean\n"),
            std::string::npos)
      << csv;
  EXPECT_NE(csv.find(",0.200000," + std::to_string(slam.map_error_bim->stats.rmse) + ",0.000000,1.000000,0.500000,," +
                     std::to_string(slam.dense_error_bim->stats.rmse) +
                     ",,3,0.750000,0.400000,4,3,0,1,5,2,3,2,2.000000,"
                     "2.000000,3.000000,0.030000,0.030000,0.040000,1,1.000000,1.000000,1.000000,0.020000,0.020000,"
                     "0.020000,,,,,,40.000000,12,0.050000,0.003000,0.200000,2,0.018028,,,,,,\n"),
            std::string::npos)
      << csv;
  EXPECT_NE(csv.find("s,opencv-odometry,0,10,1,0.100000,,30" + std::string(50, ',') + "\n"), std::string::npos) << csv;

  // summary.md: the tables per scenario, with every value the SLAM run has and dashes elsewhere.
  const std::string md = SummaryMarkdown({peer, slam});
  EXPECT_NE(md.find("### s\n"), std::string::npos) << md;
  EXPECT_NE(md.find("| opencv-odometry | 100.0 | – | – | 100.0 % | – | – | – | – |"), std::string::npos) << md;
  EXPECT_NE(md.find("| bim | 100.0 | 200.0 | – | 100.0 % |"), std::string::npos) << md;
  // The within-maps ATE is only in the last table, labelled a diagnostic, with the map count.
  const size_t diagnostic = md.find("Diagnostic, not a result");
  ASSERT_NE(diagnostic, std::string::npos) << md;
  EXPECT_GT(diagnostic, md.find("Runtime (ms")) << md;
  EXPECT_NE(md.find("| maps | ATE within maps (diagnostic: each map aligned by itself; not comparable to the paper) |",
                    diagnostic),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| bim | 2 | 18.0 |", diagnostic), std::string::npos) << md;
  EXPECT_NE(md.find("| opencv-odometry | – | – |", diagnostic), std::string::npos) << md;
  EXPECT_EQ(md.substr(0, diagnostic).find("18.0"), std::string::npos) << md;
  EXPECT_NE(md.find("| bim | 75.0 % | 40.0 % | 4 / 0 / 1 | 1 / 2 / 3 | 1.00 / 1.00 / 1.00 | 20 / 20 / 20 | "
                    "2.00 / 2.00 / 3.00 | 30 / 30 / 40 | 0.0 % / 100.0 % / 50.0 % |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| opencv-odometry | – | – | – | – | – | – | – | – | – |"), std::string::npos) << md;
  EXPECT_NE(md.find("| bim | 30.0 | – | – | – | – | – | 40.0 | 12 | 0.0500 | 0.003 | 0.200 |"), std::string::npos)
      << md;
}

// Issue #21: the headline is the full ATE (every estimated frame, one alignment); the ATE within
// maps, which drops the dead-reckoned frames and aligns each map by itself, is never in the first
// table and shows only in a later one labelled a diagnostic.
TEST(Summary, FirstTableIsTheFullAteAndWithinMapsOnlyADiagnostic) {
  RunResult r;
  r.scenario = "cs3-furn";
  r.mode = "bim";
  r.seed = 1;
  r.frames = 100;
  r.tracked_fraction = 0.9;
  r.ate_rmse_m = 6.740;
  r.ate_per_map = {{0.0, 50.0, 40, 0.060}, {60.0, 180.0, 50, 0.079}};
  r.ate_within_maps_rmse_m = 0.071;
  const std::string md = SummaryMarkdown({r});
  const std::string first_table = md.substr(0, md.find("\n\n", md.find("| scenario |")));
  EXPECT_EQ(md.rfind("Full ATE RMSE in mm: every frame the run estimated, one SE(3) alignment for the whole "
                     "trajectory",
                     0),
            0u)
      << md;
  EXPECT_NE(first_table.find("| cs3-furn | 6740.0 |"), std::string::npos) << first_table;
  EXPECT_EQ(first_table.find("71.0"), std::string::npos) << first_table;
  EXPECT_EQ(first_table.find("within"), std::string::npos) << first_table;
  // The per-scenario trajectory table shows the full ATE, not the within-maps figure.
  const size_t diagnostic = md.find("Diagnostic, not a result");
  ASSERT_NE(diagnostic, std::string::npos) << md;
  EXPECT_NE(md.find("| mode | full ATE | ATE, BIM frame |"), std::string::npos) << md;
  EXPECT_EQ(md.substr(0, diagnostic).find("71.0"), std::string::npos) << md;
  EXPECT_EQ(md.substr(0, diagnostic).find("ATE within maps"), std::string::npos) << md;
  // The diagnostic table is the last one and says what the figure is.
  EXPECT_EQ(md.find("\n### ", diagnostic), std::string::npos) << md;
  EXPECT_NE(
      md.find("ATE within maps (diagnostic: each map aligned by itself; not comparable to the paper)", diagnostic),
      std::string::npos)
      << md;
  EXPECT_NE(md.find("| bim | 2 | 71.0 |", diagnostic), std::string::npos) << md;
}

}  // namespace
}  // namespace bimslam::bench
