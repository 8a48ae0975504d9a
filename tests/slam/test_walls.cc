// The walls mode's pieces: the plane manifold and the pose-wall factor (against numerical
// derivatives), wall detection on rendered frames of known walls, association and merging of
// map walls on a scripted sequence, and the geometric segmenter on ICL-NUIM's office walls.
#include <ceres/gradient_checker.h>
#include <ceres/manifold_test_utils.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <set>

#include "backend/plane_factor.h"
#include "bimslam/core/random.h"
#include "bimslam/scenes/materials.h"
#include "bimslam/scenes/scene.h"
#include "bimslam/sim/frame_source.h"
#include "bimslam/sim/renderer.h"
#include "bimslam/slam/map.h"
#include "bimslam/slam/walls.h"
#include "support/test_support.h"
#include "walls/wall_mapper.h"

namespace bimslam::slam {
namespace {

constexpr double kDegree = M_PI / 180.0;

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0));
}

TEST(PlaneManifold, InvariantsHoldForWallsAndFloors) {
  const std::unique_ptr<ceres::Manifold> manifold(NewPlaneManifold());
  Rng rng(3);
  // A wall-like normal (equatorial chart) and a floor-like one (the turned chart near the pole).
  for (const Eigen::Vector3d& n : {Eigen::Vector3d(0.8, -0.6, 0.05), Eigen::Vector3d(0.05, 0.02, 1.0)}) {
    const PlaneBlock x = ToBlock(Plane(n, -2.5));
    for (int trial = 0; trial < 5; ++trial) {
      const Eigen::Vector3d delta(0.1 * StandardNormal(rng), 0.1 * StandardNormal(rng), 0.2 * StandardNormal(rng));
      const PlaneBlock y = ToBlock(Plane(Eigen::Vector3d(n.x() + 0.05 * StandardNormal(rng), n.y(), n.z()), -2.3));
      using namespace ceres;  // the invariants macro names ceres' matchers and Vector unqualified
      const Vector xv = Eigen::Map<const Eigen::Vector4d>(x.data());
      const Vector yv = Eigen::Map<const Eigen::Vector4d>(y.data());
      const Vector dv = delta;
      const ceres::Manifold& plane_manifold = *manifold;
      EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(plane_manifold, xv, dv, yv, 1e-9);
    }
  }
}

TEST(PlaneManifold, PlusMovesLikeThePlaneOplus) {
  // In the equatorial chart Plus is the core Plane::Oplus.
  const Plane p(Eigen::Vector3d(0.3, 0.9, -0.1), 1.7);
  const Eigen::Vector3d delta(0.02, -0.03, 0.05);
  PlaneBlock out;
  const PlaneBlock x = ToBlock(p);
  PlaneManifoldFunctor().Plus(x.data(), delta.data(), out.data());
  EXPECT_TRUE(FromBlock(out).IsApprox(p.Oplus(delta), 1e-12));
}

PlaneObservation ObservationOf(const Plane& plane_c, double sigma_angle, double sigma_distance) {
  PlaneObservation o;
  o.plane_c = plane_c;
  o.covariance = Eigen::Vector3d(sigma_angle * sigma_angle, sigma_angle * sigma_angle, sigma_distance * sigma_distance)
                     .asDiagonal();
  return o;
}

TEST(PoseWallResidual, ZeroWhenConsistentAndThePapersDifferenceOtherwise) {
  const Pose T_c_w(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.1, 1, 0.2).normalized())),
                   Eigen::Vector3d(0.5, -0.2, 1.0));
  const Plane wall_w(Eigen::Vector3d(0.6, 0.8, 0.0), -3.0);
  const Plane seen_c = wall_w.Transformed(T_c_w);
  const PlaneBlock wall = ToBlock(wall_w);
  const Eigen::Quaterniond& q = T_c_w.quaternion();
  const double q_block[4] = {q.x(), q.y(), q.z(), q.w()};
  double r[3];
  PoseWallResidual(ObservationOf(seen_c, 0.01, 0.01), 1.0)(q_block, T_c_w.translation().data(), wall.data(), r);
  EXPECT_NEAR(Eigen::Vector3d(r[0], r[1], r[2]).norm(), 0.0, 1e-9);

  // Unwhitened (unit sigmas) and with the fit frame the camera's, it is (T_c_w pi_w) (-) pi~_c.
  const Plane other_c = seen_c.Oplus(Eigen::Vector3d(0.03, -0.02, 0.04));
  PoseWallResidual(ObservationOf(other_c, 1.0, 1.0), 1.0)(q_block, T_c_w.translation().data(), wall.data(), r);
  const Eigen::Vector3d expected = Ominus(seen_c, other_c);
  EXPECT_NEAR(r[0], expected.x(), 1e-9);
  EXPECT_NEAR(r[1], expected.y(), 1e-9);
  EXPECT_NEAR(r[2], expected.z(), 1e-9);
}

TEST(PoseWallResidual, JacobiansMatchNumericalDerivatives) {
  Rng rng(5);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::Vector3d axis(StandardNormal(rng), StandardNormal(rng), StandardNormal(rng));
    const Pose T_c_w(Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * UniformUnit(rng), axis.normalized())),
                     Eigen::Vector3d(StandardNormal(rng), StandardNormal(rng), StandardNormal(rng)));
    const Plane wall_w(Eigen::Vector3d(StandardNormal(rng), StandardNormal(rng), 0.1 * StandardNormal(rng)),
                       -2.0 - UniformUnit(rng));
    // The observation a little off the prediction, with an anisotropic covariance.
    PlaneObservation o = ObservationOf(wall_w.Transformed(T_c_w).Oplus(Eigen::Vector3d(0.02, 0.01, -0.03)), 0.01, 0.02);
    o.covariance(0, 2) = o.covariance(2, 0) = 0.5 * 0.01 * 0.02;
    std::unique_ptr<ceres::CostFunction> cost(PoseWallResidual::Create(o, 1.0));
    ceres::EigenQuaternionManifold quaternion_manifold;
    std::unique_ptr<ceres::Manifold> plane_manifold(NewPlaneManifold());
    const std::vector<const ceres::Manifold*> manifolds{&quaternion_manifold, nullptr, plane_manifold.get()};
    ceres::NumericDiffOptions numeric;
    ceres::GradientChecker checker(cost.get(), &manifolds, numeric);
    const Eigen::Quaterniond& q = T_c_w.quaternion();
    const double q_block[4] = {q.x(), q.y(), q.z(), q.w()};
    const PlaneBlock wall = ToBlock(wall_w);
    const double* parameters[3] = {q_block, T_c_w.translation().data(), wall.data()};
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(parameters, 1e-6, &results)) << results.error_log;
  }
}

TEST(PointOnWallResidual, IsTheWhitenedDistanceWithNumericalJacobians) {
  Rng rng(8);
  for (int trial = 0; trial < 10; ++trial) {
    const Plane wall(Eigen::Vector3d(StandardNormal(rng), StandardNormal(rng), 0.1 * StandardNormal(rng)),
                     2.0 * StandardNormal(rng));
    const Eigen::Vector3d p(StandardNormal(rng), StandardNormal(rng), StandardNormal(rng));
    std::unique_ptr<ceres::CostFunction> cost(PointOnWallResidual::Create(0.02));
    std::unique_ptr<ceres::Manifold> plane_manifold(NewPlaneManifold());
    const std::vector<const ceres::Manifold*> manifolds{plane_manifold.get(), nullptr};
    ceres::GradientChecker checker(cost.get(), &manifolds, ceres::NumericDiffOptions());
    const PlaneBlock block = ToBlock(wall);
    const double* parameters[2] = {block.data(), p.data()};
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(parameters, 1e-6, &results)) << results.error_log;
    double r = 0.0;
    PointOnWallResidual(0.02)(block.data(), p.data(), &r);
    EXPECT_NEAR(r, wall.SignedDistance(p) / 0.02, 1e-9);
  }
}

// ---- detection on rendered frames -------------------------------------------------------------

void AddQuad(scenes::Scene& scene, const std::array<Eigen::Vector3f, 4>& corners, SemanticClass semantic,
             std::uint32_t instance, std::int32_t wall_index) {
  scenes::Mesh m;
  m.name = "quad";
  m.material = 0;
  m.label = {semantic, instance, wall_index, static_cast<std::int8_t>(wall_index >= 0 ? 1 : 0)};
  m.positions.assign(corners.begin(), corners.end());
  const Eigen::Vector3f normal = (corners[1] - corners[0]).cross(corners[2] - corners[0]).normalized();
  m.normals.assign(4, normal);
  m.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}, {0, 2, 1}, {0, 3, 2}};  // both sides
  scene.meshes.push_back(m);
}

TEST(PlaneDetector, RenderedWallAtTwoMetresWithinADegreeAndTwoCentimetres) {
  // World = the depth camera at the identity pose (x right, y down, z ahead). A wall turned 25
  // degrees about the vertical, 2 m ahead, and the floor 0.8 m below the camera.
  scenes::Scene scene;
  scene.materials.push_back(scenes::MakeMaterial(scenes::MaterialKind::kPaint, 1));
  const double yaw = 25.0 * kDegree;
  const Eigen::Vector3d n_w(std::sin(yaw), 0.0, -std::cos(yaw));  // towards the camera
  const Eigen::Vector3d along(std::cos(yaw), 0.0, std::sin(yaw));
  const Eigen::Vector3d centre(0.0, 0.0, 2.0);
  const auto corner = [&](double s, double y) -> Eigen::Vector3f {
    const Eigen::Vector3d p = centre + s * along + Eigen::Vector3d(0, y, 0);
    return p.cast<float>();
  };
  AddQuad(scene, {corner(-4, -2), corner(4, -2), corner(4, 0.8), corner(-4, 0.8)}, SemanticClass::kWall, 1, 0);
  AddQuad(scene,
          {Eigen::Vector3f(-5, 0.8f, 0.2f), Eigen::Vector3f(5, 0.8f, 0.2f), Eigen::Vector3f(5, 0.8f, 6),
           Eigen::Vector3f(-5, 0.8f, 6)},
          SemanticClass::kFloor, 2, -1);
  const Plane wall_w = Plane::FromPointNormal(centre, n_w);
  const Plane floor_w(Eigen::Vector3d(0, -1, 0), 0.8);

  sim::RenderOptions options;
  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(2);
  const sim::Renderer renderer(scene, options, device, pool);
  const sim::RenderedFrame f = renderer.Render([](std::int64_t) { return Pose::Identity(); }, 0, 7);
  const RgbdFrame frame = f.ToRgbdFrame();
  const CameraModel camera = renderer.colour_camera();

  OracleSegmenterOptions perfect;
  perfect.miss_probability = perfect.hole_probability = perfect.bleed_probability = 0.0;
  perfect.false_positive_probability = 0.0;
  perfect.border_pixels = 0;
  const auto segmenter = MakeOracleSegmenter(perfect, 1);
  const Eigen::Vector3d up_c = f.T_w_colour.quaternion().conjugate() * Eigen::Vector3d(0, -1, 0);
  const Segmentation segmentation = segmenter->Segment(frame, camera, up_c);
  ASSERT_EQ(segmentation.kinds.size(), 2u);
  Rng rng(9);
  const PlaneDetector detector(camera, {});
  const std::vector<PlaneObservation> planes = detector.Detect(frame, segmentation, up_c, rng);
  ASSERT_EQ(planes.size(), 2u);
  const Pose T_colour_w = f.T_w_colour.Inverse();
  for (const PlaneObservation& o : planes) {
    const Plane truth = (o.floor ? floor_w : wall_w).Transformed(T_colour_w);
    EXPECT_LT(AngleBetween(o.plane_c.normal(), truth.normal()), 1.0 * kDegree) << (o.floor ? "floor" : "wall");
    // The wall: 2 cm at 2 m. The floor is seen at grazing incidence out to a few metres, where
    // the depth noise grows with z^2: 3 cm.
    EXPECT_LT(std::abs(o.plane_c.d() - truth.d()), o.floor ? 0.03 : 0.02) << (o.floor ? "floor" : "wall");
    EXPECT_GT(o.plane_c.d(), 0.0);  // oriented towards the camera
    // The covariance says how well: the angle sigma is well below a degree at 2 m.
    EXPECT_LT(std::sqrt(o.covariance(0, 0)), 1.0 * kDegree);
    if (!o.floor) {
      ASSERT_EQ(o.votes.size(), 1u);
      EXPECT_EQ(o.votes.begin()->first, 1);  // wall 0, face +1
    }
  }
}

// The wall and floor pixels of a frame as two regions, as a segmenter that takes instances from
// connected pieces of its wall mask gives them: walls meeting at a corner are one region.
Segmentation WallAndFloorRegions(const RgbdFrame& frame) {
  const PixelLabels& l = *frame.labels;
  Segmentation s;
  s.region = Image<std::int32_t>(l.semantic.width(), l.semantic.height(), -1);
  s.kinds = {RegionKind::kWall, RegionKind::kFloor};
  for (int i = 0; i < l.semantic.width() * l.semantic.height(); ++i) {
    if (l.semantic.data()[i] == SemanticClass::kWall) s.region.data()[i] = 0;
    if (l.semantic.data()[i] == SemanticClass::kFloor) s.region.data()[i] = 1;
  }
  return s;
}

TEST(PlaneDetector, FurtherPlanesPerRegionFindBothWallsOfACornerInOneRegion) {
  // World = the depth camera at the identity pose. Two walls meet in a corner 3 m ahead, each
  // turned 45 degrees from the view, both facing the camera; the floor 0.8 m below.
  scenes::Scene scene;
  scene.materials.push_back(scenes::MakeMaterial(scenes::MaterialKind::kPaint, 1));
  const Eigen::Vector3d corner(0.3, 0.0, 3.0);
  const Eigen::Vector3d left = Eigen::Vector3d(-1, 0, -1).normalized(), right = Eigen::Vector3d(1, 0, -1).normalized();
  const auto at = [&](const Eigen::Vector3d& along, double s, double y) -> Eigen::Vector3f {
    return (corner + s * along + Eigen::Vector3d(0, y, 0)).cast<float>();
  };
  AddQuad(scene, {at(left, 0, -2), at(left, 4, -2), at(left, 4, 0.8), at(left, 0, 0.8)}, SemanticClass::kWall, 1, 0);
  AddQuad(scene, {at(right, 0, -2), at(right, 4, -2), at(right, 4, 0.8), at(right, 0, 0.8)}, SemanticClass::kWall, 2,
          1);
  AddQuad(scene,
          {Eigen::Vector3f(-5, 0.8f, 0.2f), Eigen::Vector3f(5, 0.8f, 0.2f), Eigen::Vector3f(5, 0.8f, 6),
           Eigen::Vector3f(-5, 0.8f, 6)},
          SemanticClass::kFloor, 3, -1);
  const Plane left_w = Plane::FromPointNormal(corner, Eigen::Vector3d(1, 0, -1).normalized());
  const Plane right_w = Plane::FromPointNormal(corner, Eigen::Vector3d(-1, 0, -1).normalized());

  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(2);
  const sim::Renderer renderer(scene, sim::RenderOptions{}, device, pool);
  const sim::RenderedFrame f = renderer.Render([](std::int64_t) { return Pose::Identity(); }, 0, 7);
  const RgbdFrame frame = f.ToRgbdFrame();
  const CameraModel camera = renderer.colour_camera();
  const Eigen::Vector3d up_c = f.T_w_colour.quaternion().conjugate() * Eigen::Vector3d(0, -1, 0);
  const Segmentation regions = WallAndFloorRegions(frame);
  const Pose T_colour_w = f.T_w_colour.Inverse();

  const auto walls_found = [&](int max_planes) {
    WallDetectorOptions options;
    options.max_planes_per_region = max_planes;
    Rng rng(9);
    std::vector<PlaneObservation> walls;
    for (PlaneObservation& o : PlaneDetector(camera, options).Detect(frame, regions, up_c, rng)) {
      if (!o.floor) walls.push_back(std::move(o));
    }
    return walls;
  };
  // One plane per region: neither wall holds min_inlier_fraction (0.6) of the region alone, or
  // one does and the other is lost; never both.
  EXPECT_LT(walls_found(1).size(), 2u);
  // Up to three: both, each on its own wall (by its pixels' labels) and its plane.
  const std::vector<PlaneObservation> walls = walls_found(3);
  ASSERT_EQ(walls.size(), 2u);
  std::set<std::int64_t> seen;
  for (const PlaneObservation& o : walls) {
    const auto majority = std::max_element(o.votes.begin(), o.votes.end(),
                                           [](const auto& a, const auto& b) { return a.second < b.second; });
    ASSERT_NE(majority, o.votes.end());
    EXPECT_GT(majority->second, 0.9 * o.inliers);
    seen.insert(majority->first);
    const Plane truth = (majority->first == 1 ? left_w : right_w).Transformed(T_colour_w);
    EXPECT_LT(AngleBetween(o.plane_c.normal(), truth.normal()), 1.0 * kDegree) << majority->first;
    EXPECT_LT(std::abs(o.plane_c.d() - truth.d()), 0.03) << majority->first;
  }
  EXPECT_EQ(seen, (std::set<std::int64_t>{1, 3}));  // wall 0 face +1, wall 1 face +1
}

// ---- association and merging --------------------------------------------------------------------

// An observation of the wall x = x0 (normal -x, facing a camera at smaller x... in the world)
// seen over y in [y0, y1], from a keyframe at the identity pose with the world as its frame.
PlaneObservation WallSegment(const Plane& plane_w, const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  PlaneObservation o;
  o.plane_c = plane_w;
  o.covariance = Eigen::Vector3d(1e-4, 1e-4, 1e-4).asDiagonal();
  for (int i = 0; i <= 20; ++i) {
    const Eigen::Vector3d p = from + (to - from) * (i / 20.0);
    o.points_c.push_back(p);
    o.points_c.push_back(p + Eigen::Vector3d(0, 0, 2.0));
  }
  o.centroid_c = 0.5 * (from + to) + Eigen::Vector3d(0, 0, 1.0);
  return o;
}

TEST(WallMapper, AssociatesGrowsKeepsFacesApartAndMerges) {
  Map map(ScalePyramid(8, 1.2));
  const WallsOptions options;
  const Eigen::Vector3d up(0, 0, 1);
  const Plane face_a(Eigen::Vector3d(-1, 0, 0), 3.0);   // x = 3, facing -x
  const Plane face_b(Eigen::Vector3d(1, 0, 0), -3.15);  // x = 3.15, the wall's other face, facing +x
  auto keyframe = [&]() { return map.AddKeyFrame(0, Pose::Identity(), Features{}).id; };

  InsertWallObservations(map, keyframe(), {WallSegment(face_a, {3, 0, 0}, {3, 2, 0})}, options, up);
  ASSERT_EQ(map.walls().size(), 1u);
  // The same face seen further along, overlapping: the same wall, now longer.
  InsertWallObservations(map, keyframe(), {WallSegment(face_a, {3, 1.5, 0}, {3, 3.5, 0})}, options, up);
  ASSERT_EQ(map.walls().size(), 1u);
  EXPECT_NEAR(map.walls().begin()->second.Length(), 3.5, 1e-9);
  EXPECT_EQ(map.walls().begin()->second.observations, 2);
  // The other face 15 cm behind: anti-parallel, a wall of its own.
  InsertWallObservations(map, keyframe(), {WallSegment(face_b, {3.15, 0, 0}, {3.15, 2, 0})}, options, up);
  EXPECT_EQ(map.walls().size(), 2u);
  // Far along the first face after a gap: a separate wall until a view bridges the two.
  InsertWallObservations(map, keyframe(), {WallSegment(face_a, {3, 5, 0}, {3, 7, 0})}, options, up);
  EXPECT_EQ(map.walls().size(), 3u);
  const int merges =
      InsertWallObservations(map, keyframe(), {WallSegment(face_a, {3, 3.2, 0}, {3, 5.3, 0})}, options, up);
  EXPECT_EQ(merges, 1);
  EXPECT_EQ(map.walls().size(), 2u);
  int face_a_walls = 0;
  for (const auto& [id, w] : map.walls()) {
    if (w.plane_w.normal().x() < 0) {
      ++face_a_walls;
      EXPECT_NEAR(w.Length(), 7.0, 1e-9);
      EXPECT_EQ(w.observations, 4);
    }
  }
  EXPECT_EQ(face_a_walls, 1);
  // Every keyframe's observation points at a wall that exists.
  for (const auto& [kid, kf] : map.keyframes()) {
    for (const auto& [wall, o] : kf.walls) EXPECT_TRUE(map.walls().count(wall)) << kid;
  }
  // A plane 30 cm off is not the same wall.
  EXPECT_EQ(AssociateWall(map, WallSegment(Plane(Eigen::Vector3d(-1, 0, 0), 3.3), {3.3, 0, 0}, {3.3, 2, 0}), Pose(),
                          options, up),
            kNoId);
}

// ---- the geometric segmenter on synthetic depth ------------------------------------------------

// Depth of a synthetic scene with the stereo noise, k on 1/z: `surfaces(r, hit)` calls
// hit(z, id) for each surface the pixel ray r = (x, y, 1) meets at depth z; the nearest (beyond
// 0.1 m) is the pixel's, and its id goes into `truth` (0: none).
template <typename Surfaces>
RgbdFrame NoisyDepth(const CameraModel& camera, double k, std::uint64_t seed, Image<int>* truth,
                     const Surfaces& surfaces) {
  RgbdFrame f;
  f.depth = Image<float>(camera.width, camera.height, std::numeric_limits<float>::quiet_NaN());
  *truth = Image<int>(camera.width, camera.height, 0);
  Rng rng(seed);
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector3d r((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0);
      double best = std::numeric_limits<double>::infinity();
      int surface = 0;
      surfaces(r, [&](double z, int id) {
        if (z > 0.1 && z < best) {
          best = z;
          surface = id;
        }
      });
      (*truth)(u, v) = surface;
      f.depth(u, v) = static_cast<float>(1.0 / (1.0 / best + k * StandardNormal(rng)));
    }
  }
  return f;
}

// A room seen from a camera held level 1.4 m above the floor (camera frame: x right, y down, z
// ahead): a wall 4 m ahead, a wall 1.5 m to the left, the floor and the ceiling, and optionally
// a desk front 3 m ahead, 0.75 m high. Depth carries the stereo noise, k on 1/z; each pixel's
// surface is returned in `truth` (0 none, 1 front wall, 2 left wall, 3 floor, 4 ceiling, 5 desk).
RgbdFrame Room(const CameraModel& camera, double k, bool desk, Image<int>* truth, std::uint64_t seed) {
  return NoisyDepth(camera, k, seed, truth, [desk](const Eigen::Vector3d& r, const auto& hit) {
    hit(4.0, 1);
    if (r.x() < 0) hit(-1.5 / r.x(), 2);
    if (r.y() > 0) hit(1.4 / r.y(), 3);
    if (r.y() < 0) hit(-1.3 / r.y(), 4);
    if (desk) {
      const Eigen::Vector3d p = r * 3.0;
      if (p.x() > -0.6 && p.x() < 0.6 && p.y() > 0.65 && p.y() < 1.4) hit(3.0, 5);
    }
  });
}

// The share of each true surface's pixels held by the one region that holds most of them, and
// that region's kind (nullopt: in no kept region).
std::map<int, std::pair<double, std::optional<RegionKind>>> Coverage(const Segmentation& s, const Image<int>& truth) {
  std::map<int, std::map<int, int>> counts;
  std::map<int, int> totals;
  for (int v = 0; v < truth.height(); ++v) {
    for (int u = 0; u < truth.width(); ++u) {
      ++totals[truth(u, v)];
      ++counts[truth(u, v)][s.region(u, v)];
    }
  }
  std::map<int, std::pair<double, std::optional<RegionKind>>> out;
  for (const auto& [surface, by_region] : counts) {
    int best_region = -1, best = 0;
    for (const auto& [region, n] : by_region) {
      if (region >= 0 && n > best) {
        best = n;
        best_region = region;
      }
    }
    out[surface] = {static_cast<double>(best) / totals[surface],
                    best_region >= 0 ? std::optional<RegionKind>(s.kinds[best_region]) : std::nullopt};
  }
  return out;
}

TEST(GeometricSegmenter, FindsTheWallsAndTheFloorOfARoomInNoisyDepth) {
  const CameraModel camera = CameraModel::Pinhole(424, 240, 307.5, 307.5, 211.5, 119.5);
  const GeometricSegmenterOptions options;
  Image<int> truth;
  // The D435's noise at 424x240 (k = 0.0075 / m): 12 cm at 4 m.
  const RgbdFrame frame = Room(camera, options.noise_at_1m, /*desk=*/false, &truth, 1);
  const Segmentation s = MakeGeometricSegmenter(options)->Segment(frame, camera, Eigen::Vector3d(0, -1, 0));
  const auto coverage = Coverage(s, truth);
  // Each wall almost whole in one region of its kind (cells on the edges between surfaces fit
  // neither plane, and border pixels within the noise of both go to either).
  EXPECT_GT(coverage.at(1).first, 0.9);
  EXPECT_EQ(coverage.at(1).second, RegionKind::kWall);
  EXPECT_GT(coverage.at(2).first, 0.9);
  EXPECT_EQ(coverage.at(2).second, RegionKind::kWall);
  // The floor mostly in a floor region. A known limit: where the floor and the ceiling meet the
  // far wall they have its inverse depth, and 4 m away (12 cm of noise) the strips of cells along
  // those edges fit the wall's plane within the noise, so the wall's region takes some of them.
  EXPECT_GT(coverage.at(3).first, 0.6);
  EXPECT_EQ(coverage.at(3).second, RegionKind::kFloor);
  // The ceiling faces down: never a region of its own.
  EXPECT_LT(coverage.at(4).first, 0.25);
  EXPECT_NE(coverage.at(4).second, RegionKind::kFloor);
  // No region spans two surfaces beyond those edges.
  std::map<int, std::map<int, int>> surfaces_of;
  for (int v = 0; v < truth.height(); ++v) {
    for (int u = 0; u < truth.width(); ++u) {
      if (s.region(u, v) >= 0) ++surfaces_of[s.region(u, v)][truth(u, v)];
    }
  }
  for (const auto& [region, by_surface] : surfaces_of) {
    int total = 0, most = 0;
    for (const auto& [surface, n] : by_surface) {
      total += n;
      most = std::max(most, n);
    }
    EXPECT_GT(static_cast<double>(most) / total, 0.9) << "region " << region;
  }
}

TEST(GeometricSegmenter, AnObjectBelowEyeLevelBeforeAWallIsNoWall) {
  const CameraModel camera = CameraModel::Pinhole(424, 240, 307.5, 307.5, 211.5, 119.5);
  GeometricSegmenterOptions options;
  Image<int> truth;
  const RgbdFrame frame = Room(camera, options.noise_at_1m, /*desk=*/true, &truth, 2);
  const Eigen::Vector3d up(0, -1, 0);
  const auto with_rules = Coverage(MakeGeometricSegmenter(options)->Segment(frame, camera, up), truth);
  EXPECT_EQ(with_rules.at(1).second, RegionKind::kWall);  // the wall behind the desk
  EXPECT_NE(with_rules.at(5).second, RegionKind::kWall);
  // Each rule alone keeps the desk out (the wall showing around it, too: without it here);
  // without them the desk front is a vertical plane like any wall.
  options.max_before_wall_m = 0.0;
  options.max_behind_share = 1.0;
  EXPECT_NE(Coverage(MakeGeometricSegmenter(options)->Segment(frame, camera, up), truth).at(5).second,
            RegionKind::kWall);
  options.max_behind_share = GeometricSegmenterOptions{}.max_behind_share;
  options.min_top_above_camera_m = -std::numeric_limits<double>::infinity();
  EXPECT_NE(Coverage(MakeGeometricSegmenter(options)->Segment(frame, camera, up), truth).at(5).second,
            RegionKind::kWall);
  options.max_behind_share = 1.0;
  EXPECT_EQ(Coverage(MakeGeometricSegmenter(options)->Segment(frame, camera, up), truth).at(5).second,
            RegionKind::kWall);
}

// A desk 0.75 m high, 1.6 m wide, 1-2 m ahead, before a wall 4 m ahead, seen by a camera 1.5 m
// above the floor looking down by `pitch` (camera frame: x right, y down, z ahead). Surfaces: 1
// the wall, 2 the floor, 3 the desk's top, 4 its front.
Eigen::Matrix3d LookingDown(double pitch) {
  return Eigen::AngleAxisd(-pitch, Eigen::Vector3d::UnitX()).toRotationMatrix();  // R_level_c
}
RgbdFrame DeskBeforeWall(const CameraModel& camera, double k, double pitch, Image<int>* truth, std::uint64_t seed) {
  const Eigen::Matrix3d R_level_c = LookingDown(pitch);
  return NoisyDepth(camera, k, seed, truth, [&](const Eigen::Vector3d& r_c, const auto& hit) {
    // The camera's depth of a point is its parameter along r_c (z = 1), the same along r.
    const Eigen::Vector3d r = R_level_c * r_c;
    if (r.z() > 0) hit(4.0 / r.z(), 1);
    if (r.y() > 0) hit(1.5 / r.y(), 2);
    if (r.y() > 0) {
      const Eigen::Vector3d p = r * (0.75 / r.y());
      if (std::abs(p.x()) < 0.8 && p.z() > 1.0 && p.z() < 2.0) hit(0.75 / r.y(), 3);
    }
    if (r.z() > 0) {
      const Eigen::Vector3d p = r * (1.0 / r.z());
      if (std::abs(p.x()) < 0.8 && p.y() > 0.75 && p.y() < 1.5) hit(1.0 / r.z(), 4);
    }
  });
}

TEST(GeometricSegmenter, ADeskTopIsNoFloor) {
  const CameraModel camera = CameraModel::Pinhole(424, 240, 307.5, 307.5, 211.5, 119.5);
  const double pitch = 35.0 * kDegree;
  const Eigen::Vector3d up_c = LookingDown(pitch).transpose() * Eigen::Vector3d(0.0, -1.0, 0.0);
  GeometricSegmenterOptions options;
  options.min_floor_below_camera_m = 1.1;  // the heights' value (decision 0013)
  Image<int> truth;
  const RgbdFrame frame = DeskBeforeWall(camera, options.noise_at_1m, pitch, &truth, 4);
  const auto coverage = Coverage(MakeGeometricSegmenter(options)->Segment(frame, camera, up_c), truth);
  EXPECT_EQ(coverage.at(2).second, RegionKind::kFloor);  // the floor, 1.5 m below the camera
  EXPECT_NE(coverage.at(3).second, RegionKind::kFloor);  // the desk's top, 0.75 m below it
  // Without the test the desk's top faces up like the floor and is taken for it.
  options.min_floor_below_camera_m = 0.0;
  EXPECT_EQ(Coverage(MakeGeometricSegmenter(options)->Segment(frame, camera, up_c), truth).at(3).second,
            RegionKind::kFloor);
}

// A cabinet 0.42 m deep against a wall 2.5 m away, 1 m wide, seen straight on by a camera 1.4 m
// above the floor; its top at top_y (camera frame, y down). Surfaces: 1 the wall, 2 the floor,
// 3 the ceiling, 4 the side walls, 5 the cabinet's front, 6 its top, 7 its sides.
RgbdFrame CabinetBeforeWall(const CameraModel& camera, double k, double top_y, Image<int>* truth, std::uint64_t seed) {
  constexpr double kWall = 2.5, kFront = 2.08, kHalfWidth = 0.5, kFloor = 1.4;
  const auto in_cabinet = [top_y](const Eigen::Vector3d& p) {
    constexpr double kSlack = 1e-9;
    return std::abs(p.x()) <= kHalfWidth + kSlack && p.y() >= top_y - kSlack && p.y() <= kFloor &&
           p.z() >= kFront - kSlack && p.z() <= kWall;
  };
  return NoisyDepth(camera, k, seed, truth, [&](const Eigen::Vector3d& r, const auto& hit) {
    hit(kWall, 1);
    if (r.y() > 0) hit(kFloor / r.y(), 2);
    if (r.y() < 0) hit(-1.3 / r.y(), 3);
    if (r.x() != 0) hit(1.5 / std::abs(r.x()), 4);
    if (in_cabinet(r * kFront)) hit(kFront, 5);
    if (r.y() > 0 && in_cabinet(r * (top_y / r.y()))) hit(top_y / r.y(), 6);
    if (r.x() != 0 && in_cabinet(r * (kHalfWidth / std::abs(r.x())))) hit(kHalfWidth / std::abs(r.x()), 7);
  });
}

TEST(GeometricSegmenter, AnObjectWithTheWallShowingAroundItIsNoWall) {
  const CameraModel camera = CameraModel::Pinhole(424, 240, 307.5, 307.5, 211.5, 119.5);
  const Eigen::Vector3d up(0, -1, 0);
  // Two cabinets the earlier cues let through: one 0.2 m below the eye, whose top surface, not
  // the wall, shows just above its front's edge (the height cue is off here, to see this cue
  // alone); and one whose top the view cuts, which leaves those cues nothing to look at.
  for (const double top_y : {0.2, -1.0}) {
    SCOPED_TRACE(top_y);
    GeometricSegmenterOptions options;
    options.min_top_above_camera_m = -std::numeric_limits<double>::infinity();
    Image<int> truth;
    const RgbdFrame frame = CabinetBeforeWall(camera, options.noise_at_1m, top_y, &truth, 3);
    const auto with_cue = Coverage(MakeGeometricSegmenter(options)->Segment(frame, camera, up), truth);
    EXPECT_EQ(with_cue.at(1).second, RegionKind::kWall);  // the wall around it stays a wall
    EXPECT_NE(with_cue.at(5).second, RegionKind::kWall);
    // Without the cue the front is one vertical region like any wall.
    options.max_before_wall_m = 0.0;
    const auto without = Coverage(MakeGeometricSegmenter(options)->Segment(frame, camera, up), truth);
    EXPECT_GT(without.at(5).first, 0.5);
    EXPECT_EQ(without.at(5).second, RegionKind::kWall);
    EXPECT_EQ(without.at(1).second, RegionKind::kWall);
  }
}

// A notice board 12 mm proud of a wall 0.6 m away, seen from below with its top out of view: its
// own region (12 mm is 4 sigma_z here), vertical, large and cut by the image's top edge, as a
// wall close by is; only the wall around it, farther by more than one sigma_z, tells it apart.
// (Farther away, where 12 mm is within the noise, it grows into the wall's region, the wall's
// surface as far as depth can tell.)
RgbdFrame BoardOnWall(const CameraModel& camera, double k, double proud_m, Image<int>* truth, std::uint64_t seed) {
  constexpr double kWall = 0.6, kHalfWidth = 0.15, kBottom = 0.05;  // y down
  return NoisyDepth(camera, k, seed, truth, [&](const Eigen::Vector3d& r, const auto& hit) {
    hit(kWall, 1);
    const Eigen::Vector3d p = r * (kWall - proud_m);
    if (std::abs(p.x()) <= kHalfWidth && p.y() <= kBottom) hit(kWall - proud_m, 2);
  });
}

TEST(GeometricSegmenter, ABoardOnAWallIsNoWallAndTheWallStays) {
  const CameraModel camera = CameraModel::Pinhole(424, 240, 307.5, 307.5, 211.5, 119.5);
  const Eigen::Vector3d up(0, -1, 0);
  const GeometricSegmenterOptions options;
  Image<int> truth;
  const RgbdFrame board = BoardOnWall(camera, options.noise_at_1m, 0.012, &truth, 5);
  const auto coverage = Coverage(MakeGeometricSegmenter(options)->Segment(board, camera, up), truth);
  EXPECT_EQ(coverage.at(1).second, RegionKind::kWall);
  EXPECT_LT(coverage.at(2).first, 0.1);  // hardly a pixel of it in any region
  // Flush with the wall (proud by less than before_wall_min_m) it is the wall's surface.
  const RgbdFrame flush = BoardOnWall(camera, options.noise_at_1m, 0.001, &truth, 5);
  const auto flush_coverage = Coverage(MakeGeometricSegmenter(options)->Segment(flush, camera, up), truth);
  EXPECT_EQ(flush_coverage.at(1).second, RegionKind::kWall);
  EXPECT_EQ(flush_coverage.at(2).second, RegionKind::kWall);
}

// ---- the geometric segmenter on real walls ----------------------------------------------------------

TEST(GeometricSegmenter, IclOfficeWallsAgreeAcrossFramesUnderGroundTruthPoses) {
  const std::string folder = bimslam::testing::SharedData("rgbd/icl_office_kt3_100");
  BIMSLAM_REQUIRE_SHARED(folder);
  sim::IclSource source(folder);
  const CameraModel camera = source.camera();
  const auto segmenter = MakeGeometricSegmenter({});
  const PlaneDetector detector(camera, {});
  // Every tenth frame's wall detections, put in the world by the ground-truth poses. Detections
  // of one wall from different frames (normals within 10 degrees, planes within 0.3 m) must
  // agree to within what the depth noise allows at a few metres: 3 degrees and 5 cm.
  std::vector<std::pair<int, Plane>> walls_w;
  int frames = 0, sampled = 0, with_walls = 0;
  while (auto f = source.Next()) {
    if (frames++ % 10 != 0) continue;
    ++sampled;
    ASSERT_TRUE(f->T_w_c);
    // ICL-NUIM's camera is held upright: up is the camera's -y.
    const Eigen::Vector3d up_c(0, -1, 0);
    const Segmentation segmentation = segmenter->Segment(f->frame, camera, up_c);
    Rng rng(frames);
    bool any = false;
    for (const PlaneObservation& o : detector.Detect(f->frame, segmentation, up_c, rng)) {
      if (o.floor) continue;
      walls_w.emplace_back(frames, o.plane_c.Transformed(*f->T_w_c));
      any = true;
    }
    with_walls += any ? 1 : 0;
  }
  EXPECT_GE(with_walls, sampled / 2) << "walls found in " << with_walls << " of " << sampled << " frames";
  int compared = 0, agreeing = 0;
  for (size_t i = 0; i < walls_w.size(); ++i) {
    for (size_t j = i + 1; j < walls_w.size(); ++j) {
      if (walls_w[i].first == walls_w[j].first) continue;
      const Plane& a = walls_w[i].second;
      const Plane& b = walls_w[j].second;
      const double angle = AngleBetween(a.normal(), b.normal());
      if (angle > 10 * kDegree || std::abs(a.d() - b.d()) > 0.3) continue;
      ++compared;
      if (angle < 3 * kDegree && std::abs(a.d() - b.d()) < 0.05) ++agreeing;
    }
  }
  ASSERT_GE(compared, 5);
  EXPECT_GE(agreeing, 0.8 * compared) << agreeing << " of " << compared;
}

// ---- the detector's fit on synthetic depth ------------------------------------------------------

// A vertical panel `width` x 2 m, centred `distance` ahead at eye level, turned `yaw` about the
// vertical from facing the camera; stereo noise k on 1/z. Its pixels are the one wall region.
RgbdFrame PanelAhead(const CameraModel& camera, double k, double distance, double yaw, double width, std::uint64_t seed,
                     Plane* plane_c, Segmentation* segmentation) {
  const Eigen::Vector3d normal(std::sin(yaw), 0.0, -std::cos(yaw));  // towards the camera
  const Eigen::Vector3d along(std::cos(yaw), 0.0, std::sin(yaw)), centre(0.0, 0.0, distance);
  *plane_c = Plane::FromPointNormal(centre, normal);
  Image<int> truth;
  RgbdFrame f = NoisyDepth(camera, k, seed, &truth, [&](const Eigen::Vector3d& r, const auto& hit) {
    const double towards = normal.dot(r);
    if (towards >= 0.0) return;
    const double z = -plane_c->d() / towards;
    const Eigen::Vector3d p = z * r - centre;
    if (std::abs(along.dot(p)) <= 0.5 * width && std::abs(p.y()) <= 1.0) hit(z, 1);
  });
  segmentation->region = Image<std::int32_t>(camera.width, camera.height, -1);
  segmentation->kinds = {RegionKind::kWall};
  for (int i = 0; i < camera.width * camera.height; ++i) {
    if (truth.data()[i] == 1) {
      segmentation->region.data()[i] = 0;
    } else {
      f.depth.data()[i] = std::numeric_limits<float>::quiet_NaN();  // nothing else in view
    }
  }
  return f;
}

// The covariance the detector gives a wall is the scatter of its fits. On a slanted wall a depth
// error along the ray moves a point only |n . ray| of itself off the plane: weighting every point
// by sigma_z alone would overstate the normal's sigma by 1 / |n . ray| (2 at 60 degrees).
TEST(PlaneDetector, TheNormalsSigmaIsTheScatterOfItsFitsOnASlantedWall) {
  const CameraModel camera = CameraModel::Pinhole(424, 240, 212.0, 212.0, 211.5, 119.5);
  WallDetectorOptions options;  // the sensor's noise: k = 0.0075 at 424x240
  const PlaneDetector detector(camera, options);
  const Eigen::Vector3d up_c(0, -1, 0);
  constexpr int kTrials = 80;
  for (const double yaw_deg : {0.0, 60.0}) {
    double squared_error = 0.0, reported = 0.0;
    int fits = 0;
    for (int trial = 0; trial < kTrials; ++trial) {
      Plane truth(Eigen::Vector3d::UnitZ(), 1.0);
      Segmentation segmentation;
      const RgbdFrame frame =
          PanelAhead(camera, options.noise_at_1m, 4.0, yaw_deg * kDegree, 1.2, 100 + trial, &truth, &segmentation);
      Rng rng(trial);
      const std::vector<PlaneObservation> planes = detector.Detect(frame, segmentation, up_c, rng);
      if (planes.size() != 1) continue;
      const PlaneObservation& o = planes.front();
      squared_error += std::pow(AngleBetween(o.plane_c.normal(), truth.normal()), 2);
      // The angular part, less the floor kept for unmodelled error, per independent sample: the
      // detector counts every sample as standing for sample_stride^2 correlated pixels, which
      // this depth (independent per pixel) does not have.
      const double floor = 2.0 * std::pow(0.3 * kDegree, 2);
      reported += (o.covariance(0, 0) + o.covariance(1, 1) - floor) / (options.sample_stride * options.sample_stride);
      ++fits;
    }
    ASSERT_GE(fits, kTrials - 2) << "yaw " << yaw_deg;
    // Mean squared angle over ~2 x 80 degrees of freedom: within +-34 % (3 sigma of a
    // chi-square mean with 160 degrees of freedom).
    const double ratio = squared_error / reported;
    EXPECT_GT(ratio, 0.66) << "yaw " << yaw_deg << ": the covariance overstates the scatter";
    EXPECT_LT(ratio, 1.34) << "yaw " << yaw_deg << ": the covariance understates the scatter";
    std::printf("yaw %.0f: scatter / covariance %.2f\n", yaw_deg, ratio);
  }
}

// A wall's length is what the camera saw of it: the inliers' rays met with the fitted plane, not
// their noisy points, which the depth noise scatters along the rays. At 2 m (sigma_z 3 cm) a
// strip 0.3 m wide turned 70 degrees would otherwise measure about 0.45 m (its inliers reach
// 3 sigma_z along rays at sin 70 deg to it, at both ends), longer than the detector's 0.4 m
// minimum, as a door's reveal does.
TEST(PlaneDetector, AStripNarrowerThanTheMinimumLengthIsNoWall) {
  const CameraModel camera = CameraModel::Pinhole(424, 240, 212.0, 212.0, 211.5, 119.5);
  const WallDetectorOptions options;
  ASSERT_DOUBLE_EQ(options.min_length_m, 0.4);
  const PlaneDetector detector(camera, options);
  const Eigen::Vector3d up_c(0, -1, 0);
  int narrow = 0, wide = 0;
  constexpr int kTrials = 10;
  for (int trial = 0; trial < kTrials; ++trial) {
    Plane truth(Eigen::Vector3d::UnitZ(), 1.0);
    Segmentation segmentation;
    Rng rng(trial);
    const RgbdFrame strip =
        PanelAhead(camera, options.noise_at_1m, 2.0, 70.0 * kDegree, 0.3, 200 + trial, &truth, &segmentation);
    narrow += static_cast<int>(detector.Detect(strip, segmentation, up_c, rng).size());
    const RgbdFrame panel =
        PanelAhead(camera, options.noise_at_1m, 2.0, 70.0 * kDegree, 0.6, 300 + trial, &truth, &segmentation);
    wide += static_cast<int>(detector.Detect(panel, segmentation, up_c, rng).size());
  }
  EXPECT_EQ(narrow, 0) << "a 0.3 m strip taken for a wall";
  EXPECT_EQ(wide, kTrials) << "the same wall 0.6 m wide, where only its length differs";
}

}  // namespace
}  // namespace bimslam::slam
