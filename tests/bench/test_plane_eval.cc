// Wall detection precision and recall, map-wall plane errors and the keyframe dense cloud on
// hand-made cases whose answers follow from the geometry.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "bimslam/bench/map_eval.h"
#include "bimslam/bench/plane_eval.h"
#include "bimslam/bench/slam_mode.h"
#include "bimslam/bim/perturb.h"
#include "bimslam/sim/d435i_profile.h"

namespace bimslam::bench {
namespace {

using Vec3 = Eigen::Vector3d;
constexpr double kDeg = 3.14159265358979323846 / 180.0;

bim::Wall WallAlongX(double length = 4.0) {
  bim::Wall w;
  w.id = "w0";
  w.start = Vec3(0, 0, 0);
  w.end = Vec3(length, 0, 0);
  w.height = 3.0;
  w.thickness = 0.2;
  w.normal = bim::Wall::NormalFor(w.start, w.end);  // +y: face +1 at y = +0.1
  return w;
}

// A labelled quad a-b-c-d (two triangles, wound a-b-c, a-c-d).
scenes::Mesh Quad(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, SemanticClass semantic, std::int32_t wall,
                  int face) {
  scenes::Mesh m;
  m.label = {semantic, 1, wall, static_cast<std::int8_t>(face)};
  for (const Vec3* p : {&a, &b, &c, &d}) {
    m.positions.push_back(p->cast<float>());
    m.normals.push_back(Eigen::Vector3f::UnitZ());  // deliberately wrong: not used
    m.uvs.push_back(Eigen::Vector2f::Zero());
  }
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

// The face `side` of a wall as quads over [a0, a1] along it (full height), wound one way or the other.
scenes::Mesh FaceQuad(const bim::Wall& w, int side, double a0, double a1, bool flip) {
  const Vec3 o = w.start + side * 0.5 * w.thickness * w.normal, d = w.direction(), up = Vec3::UnitZ();
  const Vec3 p0 = o + a0 * d, p1 = o + a1 * d, p2 = o + a1 * d + w.height * up, p3 = o + a0 * d + w.height * up;
  if (flip) return Quad(p0, p3, p2, p1, SemanticClass::kWall, 0, side);
  return Quad(p0, p1, p2, p3, SemanticClass::kWall, 0, side);
}

// One 4 m wall: face +1 in two pieces (1 m and 3 m, wound differently), face -1, an end (face 0)
// and a cabinet in front of face +1.
scenes::Scene OneWallScene(const bim::Wall& planned, const bim::Wall& built) {
  scenes::Scene scene;
  scene.plan.walls.push_back(planned);
  scene.meshes.push_back(FaceQuad(built, +1, 0.0, 1.0, false));
  scene.meshes.push_back(FaceQuad(built, +1, 1.0, 4.0, true));
  scene.meshes.push_back(FaceQuad(built, -1, 0.0, 4.0, false));
  scene.meshes.push_back(Quad({0, -0.1, 0}, {0, 0.1, 0}, {0, 0.1, 3}, {0, -0.1, 3}, SemanticClass::kWall, 0, 0));
  scene.meshes.push_back(Quad({1, 0.6, 0}, {2, 0.6, 0}, {2, 0.6, 1}, {1, 0.6, 1}, SemanticClass::kFurniture, -1, 0));
  return scene;
}

TEST(AsBuiltWallFaces, PlaneCentroidAndAreaOfEachFaceWhateverTheWinding) {
  const bim::Wall w = WallAlongX();
  const std::vector<AsBuiltFace> faces = AsBuiltWallFaces(OneWallScene(w, w));
  ASSERT_EQ(faces.size(), 2u);  // the end and the cabinet are no faces
  EXPECT_EQ(faces[0].face, WallFace(0, -1));
  EXPECT_EQ(faces[1].face, WallFace(0, +1));
  const AsBuiltFace& front = faces[1];
  EXPECT_TRUE(front.plane_w.IsApprox(Plane(Vec3::UnitY(), -0.1), 1e-6)) << front.plane_w;
  EXPECT_TRUE(front.centroid_w.isApprox(Vec3(2.0, 0.1, 1.5), 1e-6)) << front.centroid_w.transpose();
  EXPECT_NEAR(front.area_m2, 12.0, 1e-5);
  EXPECT_TRUE(faces[0].plane_w.IsApprox(Plane(-Vec3::UnitY(), -0.1), 1e-6)) << faces[0].plane_w;

  // A wall built 5 cm off and turned by 2 degrees: the faces follow the triangles, not the plan.
  const bim::Wall built = bim::Moved(w, 0.05, 2.0 * kDeg);
  const std::vector<AsBuiltFace> moved = AsBuiltWallFaces(OneWallScene(w, built));
  ASSERT_EQ(moved.size(), 2u);
  EXPECT_TRUE(moved[1].plane_w.IsApprox(built.face(+1), 1e-5)) << moved[1].plane_w << " vs " << built.face(+1);
  EXPECT_TRUE(moved[0].plane_w.IsApprox(built.face(-1), 1e-5)) << moved[0].plane_w << " vs " << built.face(-1);
}

TEST(WallFaceOfVoteKey, DecodesTheDetectorsKeys) {
  EXPECT_EQ(WallFaceOfVoteKey(5), WallFace(2, +1));
  EXPECT_EQ(WallFaceOfVoteKey(4), WallFace(2, -1));
  EXPECT_EQ(WallFaceOfVoteKey(1), WallFace(0, +1));
  EXPECT_FALSE(WallFaceOfVoteKey(-2));  // a pixel of no wall face
  // Those vote -2 - their semantic class.
  EXPECT_EQ(NonFaceLabelOfVoteKey(-2 - static_cast<int>(SemanticClass::kFurniture)), "furniture");
  EXPECT_EQ(NonFaceLabelOfVoteKey(-2 - static_cast<int>(SemanticClass::kStud)), "stud");
  EXPECT_EQ(NonFaceLabelOfVoteKey(-2 - static_cast<int>(SemanticClass::kWall)), "wall_edge");
  EXPECT_EQ(NonFaceLabelOfVoteKey(-2), "unknown");
  EXPECT_EQ(NonFaceLabelOfVoteKey(-2 - kSemanticClassCount), "unknown");
  EXPECT_EQ(NonFaceLabelOfVoteKey(3), "unknown");
}

TEST(DetectionTolerance, FromTheSensorNoiseAndTheDetector) {
  const sim::SensorProfile d435i = sim::NamedProfile("d435i-848");
  const slam::WallsOptions walls;
  const DetectionTolerance t = DetectionTolerance::For(d435i.depth, walls);
  EXPECT_TRUE(t.Validate().empty());
  const double k = 0.08 / (424.0 * 0.05);  // DESIGN.md: RMS(z) = z^2 * 0.08 / (f b)
  EXPECT_NEAR(t.noise_per_m, k, 1e-12);
  EXPECT_EQ(t.min_face_pixels, 600u);  // 150 points at every 2nd pixel in u and v
  EXPECT_DOUBLE_EQ(t.lever_arm_m, 0.2);
  // Near, the band's floor; at 1.5 m three sigmas; the angle is what that band allows over
  // 0.2 m, until the association gate caps it.
  EXPECT_DOUBLE_EQ(t.OffsetAt(0.5), 0.01);
  EXPECT_NEAR(t.OffsetAt(1.5), 3.0 * k * 2.25, 1e-12);
  EXPECT_NEAR(t.AngleDegAt(1.5), std::atan(3.0 * k * 2.25 / 0.2) / kDeg, 1e-9);
  EXPECT_DOUBLE_EQ(t.AngleDegAt(4.0), 8.0);
  DetectionTolerance bad = t;
  bad.lever_arm_m = 0.0;
  bad.min_label_share = 1.5;
  EXPECT_EQ(bad.Validate().size(), 2u);
}

// A camera 1 m in front of face +1 (at y = 1.1), at eye height, turned 20 degrees to the left.
Pose CameraInFrontOfTheWall() {
  const Eigen::Matrix3d yaw = Eigen::AngleAxisd(20.0 * kDeg, Vec3::UnitZ()).toRotationMatrix();
  const Vec3 z_c = yaw * Vec3(0, -1, 0), y_c(0, 0, -1);
  Eigen::Matrix3d R_w_c;
  R_w_c.col(0) = y_c.cross(z_c);
  R_w_c.col(1) = y_c;
  R_w_c.col(2) = z_c;
  return Pose(R_w_c, Vec3(2.0, 1.1, 1.5));
}

slam::DetectedPlane Detection(const Plane& plane_c, const Vec3& centroid_c, std::int64_t label, double share) {
  slam::DetectedPlane d;
  d.plane_c = plane_c;
  d.centroid_c = centroid_c;
  d.label = label;
  d.label_share = share;
  return d;
}

TEST(WallDetectionScorer, RightAndWrongDetectionsOfAHandMadeFrame) {
  const bim::Wall w = WallAlongX();
  DetectionTolerance tolerance;  // the D435i at 848x480
  WallDetectionScorer scorer(AsBuiltWallFaces(OneWallScene(w, w)), tolerance);

  const Pose T_w_c = CameraInFrontOfTheWall();
  const Pose T_c_w = T_w_c.Inverse();
  const Plane truth_c = Plane(Vec3::UnitY(), -0.1).Transformed(T_c_w);
  const Vec3 on_wall_c = T_c_w * Vec3(2.3, 0.1, 1.2);
  const double z = on_wall_c.z();
  ASSERT_GT(z, 0.9);
  ASSERT_LT(z, 1.3);
  const double offset_tol = tolerance.OffsetAt(z), angle_tol = tolerance.AngleDegAt(z);
  ASSERT_LT(angle_tol, tolerance.max_angle_deg);  // not capped at this depth: the lever-arm rule applies
  // Vote keys: wall 0 face +1, wall 0 face -1, furniture.
  const std::int64_t front = 1, back = 0, furniture = -2 - static_cast<int>(SemanticClass::kFurniture);
  // A detection of face +1 moved along its normal, or turned about its centroid (about the camera's y).
  const auto shifted = [&](double by, double share) {
    const Vec3 c = on_wall_c + by * truth_c.normal();
    return Detection(Plane::FromPointNormal(c, truth_c.normal()), c, front, share);
  };
  const auto turned = [&](double deg, double share) {
    const Vec3 n = Eigen::AngleAxisd(deg * kDeg, Vec3::UnitY()) * truth_c.normal();
    return Detection(Plane::FromPointNormal(on_wall_c, n), on_wall_c, front, share);
  };
  std::vector<slam::DetectedPlane> detections = {
      Detection(truth_c, on_wall_c, front, 0.9),      // right
      shifted(0.9 * offset_tol, 0.6),                 // right, inside the band
      turned(0.9 * angle_tol, 0.8),                   // right, inside the angle
      shifted(1.1 * offset_tol, 0.9),                 // off the face
      turned(1.1 * angle_tol, 0.9),                   // turned too far
      Detection(truth_c, on_wall_c, back, 0.9),       // labelled as the other face
      Detection(truth_c, on_wall_c, front, 0.45),     // no majority
      Detection(truth_c, on_wall_c, furniture, 1.0),  // a cabinet
  };
  slam::DetectedPlane floor = Detection(truth_c, on_wall_c, front, 1.0);
  floor.floor = true;
  detections.push_back(floor);  // floors are not scored

  FrameWallTruth truth;
  truth.t_ns = 5;
  truth.T_w_c = T_w_c;
  truth.face_pixels = {{{0, +1}, 600}, {{0, -1}, 599}};  // only face +1 is in view
  scorer.AddFrame(truth, detections);
  const WallDetectionResult& r = scorer.result();
  EXPECT_EQ(r.detections, 8u);
  EXPECT_EQ(r.true_positives, 3u);
  EXPECT_EQ(r.wrong_plane, 3u);
  EXPECT_EQ(r.not_a_wall, 2u);
  ASSERT_TRUE(r.precision);
  EXPECT_DOUBLE_EQ(*r.precision, 3.0 / 8.0);
  EXPECT_EQ(r.faces_in_view, 1u);
  EXPECT_EQ(r.faces_found, 1u);
  ASSERT_EQ(r.outcomes.size(), 8u);
  // The faces come from single-precision triangles: 1e-6 m and 1e-4 deg is their resolution.
  EXPECT_NEAR(*r.outcomes[0].angle_deg, 0.0, 1e-4);
  EXPECT_NEAR(*r.outcomes[0].offset_m, 0.0, 1e-6);
  EXPECT_NEAR(*r.outcomes[1].offset_m, 0.9 * offset_tol, 1e-6);
  EXPECT_NEAR(*r.outcomes[2].angle_deg, 0.9 * angle_tol, 1e-4);
  EXPECT_NEAR(*r.outcomes[5].angle_deg, 180.0, 1e-4);  // the back face looks the other way
  EXPECT_EQ(r.outcomes[6].kind, DetectionOutcomeKind::kNotAWall);
  EXPECT_FALSE(r.outcomes[7].face);
  const std::map<std::string, size_t> why = {{"furniture", 1}, {"mixed", 1}};
  EXPECT_EQ(r.not_a_wall_by_label, why);

  // A frame where the back face is in view too and nothing is detected: recall 1 of 3.
  truth.face_pixels[{0, -1}] = 5000;
  scorer.AddFrame(truth, {});
  EXPECT_EQ(scorer.result().frames, 2u);
  EXPECT_EQ(scorer.result().faces_in_view, 3u);
  ASSERT_TRUE(scorer.result().recall);
  EXPECT_DOUBLE_EQ(*scorer.result().recall, 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(*scorer.result().precision, 3.0 / 8.0);
}

TEST(CountWallFacePixels, LabelledFacePixelsWithValidDepthInRange) {
  RgbdFrame frame;
  frame.t_ns = 7;
  frame.depth = Image<float>(4, 2, 2.0f);
  PixelLabels labels;
  labels.semantic = Image<SemanticClass>(4, 2, SemanticClass::kWall);
  labels.instance = Image<std::uint32_t>(4, 2, 1);
  labels.wall_index = Image<std::int32_t>(4, 2, 3);
  labels.wall_face = Image<std::int8_t>(4, 2, +1);
  labels.wall_face(1, 0) = -1;                                  // the other face
  frame.depth(2, 0) = std::numeric_limits<float>::quiet_NaN();  // no depth
  frame.depth(3, 0) = 6.5f;                                     // beyond range
  labels.wall_face(0, 1) = 0;                                   // an end or bare studs
  labels.semantic(1, 1) = SemanticClass::kFurniture;            // not a wall
  labels.wall_index(1, 1) = -1;
  labels.wall_face(1, 1) = 0;
  frame.labels = labels;
  const FrameWallTruth t = CountWallFacePixels(frame, Pose(), 6.0);
  EXPECT_EQ(t.t_ns, 7);
  const std::map<WallFace, size_t> expected = {{{3, -1}, 1}, {{3, +1}, 3}};
  EXPECT_EQ(t.face_pixels, expected);
  frame.labels.reset();
  EXPECT_TRUE(CountWallFacePixels(frame, Pose(), 6.0).face_pixels.empty());
}

slam::MapWall MapWallThrough(std::int64_t id, const Vec3& point, const Vec3& normal,
                             std::map<std::int64_t, int> votes) {
  slam::MapWall w;
  w.id = id;
  w.plane_w = Plane::FromPointNormal(point, normal);
  w.anchor_w = point;
  w.along_min = -1.0;
  w.along_max = 1.0;
  w.z_min = point.z() - 1.0;
  w.z_max = point.z() + 1.0;
  w.observations = 4;
  w.votes = std::move(votes);
  return w;
}

TEST(ScoreMapWallPlanes, AngleAndOffsetOfAMapWallAgainstItsFace) {
  const bim::Wall w = WallAlongX();
  const std::vector<AsBuiltFace> faces = AsBuiltWallFaces(OneWallScene(w, w));
  // The map's frame: turned by 30 degrees and moved; the walls are built in the world, then
  // expressed in the map, so that only a correct T_world_map brings them back.
  const Pose T_world_map(Eigen::AngleAxisd(30.0 * kDeg, Vec3::UnitZ()).toRotationMatrix(), Vec3(0.4, -1.0, 0.2));
  const Pose T_map_world = T_world_map.Inverse();
  // A map wall 5 cm in front of face +1, 1 m along from its centroid, turned by 2 degrees.
  const double theta = 2.0 * kDeg;
  const Vec3 centre_w(3.0, 0.15, 1.5), normal_w(-std::sin(theta), std::cos(theta), 0.0);
  const auto in_map = [&](std::int64_t id, const Vec3& c, const Vec3& n, std::map<std::int64_t, int> votes) {
    return MapWallThrough(id, T_map_world * c, T_map_world.rotation() * n, std::move(votes));
  };
  slam::MapWall floor = in_map(9, Vec3(2, 2, 0), Vec3::UnitZ(), {{1, 10}});
  floor.floor = true;
  slam::MapWall once = in_map(4, Vec3(2.0, -0.1, 1.5), -Vec3::UnitY(), {{0, 5}});  // exactly face -1
  once.observations = 1;                                                           // seen once: not stable
  const std::vector<slam::MapWall> walls = {
      in_map(3, centre_w, normal_w, {{1, 70}, {-2, 30}}),  // face +1, 70 %
      once,
      in_map(5, Vec3(1.5, 0.6, 0.5), Vec3::UnitY(), {{-10, 60}, {1, 40}}),          // the cabinet (furniture)
      in_map(6, Vec3(1.5, 0.1, 0.5), Vec3::UnitY(), {{1, 45}, {0, 30}, {-2, 25}}),  // no majority
      floor,
  };
  const MapWallPlaneErrors e = ScoreMapWallPlanes(walls, T_world_map, faces);
  EXPECT_EQ(e.walls, 4u);
  EXPECT_EQ(e.unlabelled, 2u);
  const std::map<std::string, size_t> why = {{"furniture", 1}, {"mixed", 1}};
  EXPECT_EQ(e.unlabelled_by_label, why);
  ASSERT_EQ(e.unlabelled_walls.size(), 2u);
  EXPECT_EQ(e.unlabelled_walls[0].map_wall, 5);
  EXPECT_EQ(e.unlabelled_walls[0].label, "furniture");
  EXPECT_EQ(e.unlabelled_walls[1].label, "mixed");
  ASSERT_EQ(e.scored.size(), 2u);
  const MapWallPlaneError& tilted = e.scored[0];
  EXPECT_EQ(tilted.map_wall, 3);
  EXPECT_EQ(tilted.face, WallFace(0, +1));
  EXPECT_DOUBLE_EQ(tilted.label_share, 0.7);
  EXPECT_EQ(tilted.votes, (std::map<std::int64_t, int>{{1, 70}, {-2, 30}}));
  EXPECT_NEAR(tilted.angle_deg, 2.0, 1e-6);
  // The map wall's centre is 5 cm from the face; the face's centroid (2, 0.1, 1.5) is
  // |n . ((2, 0.1, 1.5) - centre)| = |sin(theta) - 0.05 cos(theta)| from the map wall.
  const double expected = 0.5 * (0.05 + std::abs(std::sin(theta) - 0.05 * std::cos(theta)));
  EXPECT_NEAR(tilted.offset_m, expected, 1e-6);
  EXPECT_NEAR(e.scored[1].angle_deg, 0.0, 1e-4);
  EXPECT_NEAR(e.scored[1].offset_m, 0.0, 1e-6);
  EXPECT_EQ(e.angle_deg.count, 2u);
  EXPECT_NEAR(e.angle_deg.max, 2.0, 1e-6);
  EXPECT_NEAR(e.offset_m.mean, 0.5 * expected, 1e-6);
  // Stable: seen at least 3 times over at least 0.8 m (the bim options' defaults).
  EXPECT_TRUE(tilted.stable);
  EXPECT_DOUBLE_EQ(tilted.length_m, 2.0);
  EXPECT_FALSE(e.scored[1].stable);
  EXPECT_EQ(e.stable_angle_deg.count, 1u);
  EXPECT_NEAR(e.stable_offset_m.max, expected, 1e-6);
  slam::BimOptions strict;
  strict.min_length_m = 2.5;
  EXPECT_EQ(ScoreMapWallPlanes(walls, T_world_map, faces, strict).stable_angle_deg.count, 0u);
  // In the wrong frame (the map's own), the same walls are metres and degrees off.
  const MapWallPlaneErrors wrong = ScoreMapWallPlanes(walls, Pose(), faces);
  EXPECT_GT(wrong.angle_deg.max, 20.0);
}

// A 64 x 48 depth image of one plane at `depth`, but for the first row of the 8-pixel grid
// (v = 4: no depth) and its last column (u = 60: beyond the 4 m range): 5 x 7 grid points.
RgbdFrame FlatDepthFrame(std::int64_t t_ns, float depth) {
  RgbdFrame f;
  f.t_ns = t_ns;
  f.depth = Image<float>(64, 48, depth);
  for (int u = 0; u < 64; ++u) f.depth(u, 4) = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < 48; ++v) f.depth(60, v) = 4.5f;
  return f;
}

TEST(KeyframeDepthCloud, AtTheFinalPosesADenseCloudWithAKnownOffsetGivesThatRmse) {
  const CameraModel camera = CameraModel::Pinhole(64, 48, 50.0, 50.0, 31.5, 23.5);
  DenseCloudOptions options;  // every 8th pixel from the 4th: an 8 x 6 grid
  KeyframeDepthCloud cloud(camera, options);
  cloud.Keep(FlatDepthFrame(1, 2.0f));
  cloud.Keep(FlatDepthFrame(2, 2.0f));
  cloud.Keep(FlatDepthFrame(3, 2.0f));
  EXPECT_EQ(cloud.points(), 3u * 35u);

  // Final poses: keyframes 1 and 3 look at face +1 of the wall (y = 0.1) from 2 m + delta in
  // front of it; keyframe 2 was culled.
  const double delta = 0.05;
  const auto looking_at_face = [&](double x) {
    Eigen::Matrix3d R_w_c;
    R_w_c.col(0) = Vec3(-1, 0, 0);
    R_w_c.col(1) = Vec3(0, 0, -1);
    R_w_c.col(2) = Vec3(0, -1, 0);
    return Pose(R_w_c, Vec3(x, 0.1 + 2.0 + delta, 1.5));
  };
  const std::vector<slam::FramePose> keyframes = {{1, looking_at_face(1.8), slam::TrackStatus::kTracked},
                                                  {3, looking_at_face(2.2), slam::TrackStatus::kTracked}};
  EXPECT_EQ(cloud.PlacedKeyframes(keyframes), 2u);
  // The runner's extra transform (anchor and alignment) moves every point; here a shift along x.
  const Pose T_out_w(Eigen::Matrix3d::Identity(), Vec3(0.1, 0.0, 0.0));
  const std::vector<Vec3> placed = cloud.Placed(keyframes, T_out_w);
  ASSERT_EQ(placed.size(), 2u * 35u);
  for (const Vec3& p : placed) EXPECT_NEAR(p.y(), 0.1 + delta, 1e-6);

  // Scored as the runner scores it: each point is delta in front of the face and at most
  // spacing / sqrt(2) along it from the nearest sample, so the RMSE is in
  // [delta, sqrt(delta^2 + spacing^2 / 2)].
  bim::Model model;
  model.walls.push_back(WallAlongX());
  SurfaceSampling sampling;
  sampling.spacing_m = 0.01;
  MapErrorOptions within;
  within.max_distance_m = 0.5;
  const MapError e = ComputeMapError(placed, ReferenceCloud(SampleBimWalls(model, sampling)), Pose(), within);
  EXPECT_EQ(e.inliers, placed.size());
  EXPECT_GE(e.stats.rmse, delta - 1e-6);
  EXPECT_LE(e.stats.rmse, std::sqrt(delta * delta + 0.5 * sampling.spacing_m * sampling.spacing_m) + 1e-6);
}

TEST(KeyframeDepthCloud, BoundedByThinningEveryCloudDeterministically) {
  const CameraModel camera = CameraModel::Pinhole(64, 48, 50.0, 50.0, 31.5, 23.5);
  DenseCloudOptions options;
  options.max_points = 100;
  KeyframeDepthCloud a(camera, options), b(camera, options);
  std::vector<slam::FramePose> keyframes;
  for (std::int64_t t = 1; t <= 6; ++t) {
    a.Keep(FlatDepthFrame(t, 1.0f + 0.1f * t));
    b.Keep(FlatDepthFrame(t, 1.0f + 0.1f * t));
    EXPECT_LE(a.points(), options.max_points) << "after keyframe " << t;
    keyframes.push_back({t, Pose(), slam::TrackStatus::kTracked});
  }
  // 35 points per keyframe: over the cap at the 3rd (each halved to 18, later ones keep 18) and
  // at the 6th (each halved to 9).
  EXPECT_EQ(a.points(), 6u * 9u);
  const std::vector<Vec3> pa = a.Placed(keyframes, Pose()), pb = b.Placed(keyframes, Pose());
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_EQ(pa[i], pb[i]);
  // Every keyframe keeps some of its points: the cloud spans the whole run.
  for (std::int64_t t = 1; t <= 6; ++t) {
    const auto at_depth =
        std::count_if(pa.begin(), pa.end(), [&](const Vec3& p) { return std::abs(p.z() - (1.0 + 0.1 * t)) < 1e-5; });
    EXPECT_EQ(at_depth, 9) << "keyframe " << t;
  }
  DenseCloudOptions bad;
  bad.pixel_stride = 0;
  EXPECT_EQ(bad.Validate().size(), 1u);
}

}  // namespace
}  // namespace bimslam::bench
