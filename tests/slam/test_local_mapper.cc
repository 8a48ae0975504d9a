// The structural optimisation's relative-pose factors: the keyframe graph stays connected when
// the covisibility splits it, a link across a gap holds the motion measured then, and a pair's
// information is the prior's plus its shared points'.
#include "local_mapper.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <functional>
#include <map>
#include <random>
#include <set>

namespace bimslam::slam {
namespace {

const PinholeIntrinsics kIntrinsics{615.0, 615.0, 319.5, 239.5, 0.075 * 615.0};

Pose CameraAt(double x) { return Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-x, 0.0, 0.0)); }

// A keypoint (octave 0, with depth) where the camera sees p_w.
Keypoint Seen(const Pose& T_c_w, const Eigen::Vector3d& p_w) {
  const Eigen::Vector3d p_c = T_c_w * p_w;
  Keypoint k;
  k.uv = k.uv_undistorted = Eigen::Vector2d(kIntrinsics.fx * p_c.x() / p_c.z() + kIntrinsics.cx,
                                            kIntrinsics.fy * p_c.y() / p_c.z() + kIntrinsics.cy);
  k.depth = p_c.z();
  k.u_right = k.uv.x() - kIntrinsics.baseline_fx / p_c.z();
  return k;
}

// Two groups of three keyframes 0.1 m apart along x, each group seeing its own 40 points and
// none of the other's; the second group's first keyframe has lost its parent (as when a culled
// keyframe's children adopt each other).
Map TwoGroups(const ScalePyramid& pyramid) {
  Map map(pyramid);
  std::mt19937_64 rng(41);
  std::uniform_real_distribution<double> lateral(-1.0, 1.0), depth(2.0, 4.0);
  for (int group = 0; group < 2; ++group) {
    std::vector<Eigen::Vector3d> points;
    for (int p = 0; p < 40; ++p) points.emplace_back(0.3 * group + lateral(rng), 0.7 * lateral(rng), depth(rng));
    std::vector<KeyFrameId> ids;
    std::vector<PointId> point_ids(points.size(), kNoId);
    for (int k = 0; k < 3; ++k) {
      const Pose T_c_w = CameraAt(0.3 * group + 0.1 * k);
      Features f;
      for (const Eigen::Vector3d& p : points) {
        f.keypoints.push_back(Seen(T_c_w, p));
        f.descriptors.push_back({rng(), rng(), rng(), rng()});
      }
      KeyFrame& kf =
          map.AddKeyFrame(static_cast<std::int64_t>(ids.size() + 3 * group) * 100000000, T_c_w, std::move(f));
      kf.parent = k > 0 ? ids.back() : kNoId;
      ids.push_back(kf.id);
      for (size_t p = 0; p < points.size(); ++p) {
        if (point_ids[p] == kNoId) {
          point_ids[p] = map.AddPoint(points[p], kf.id, static_cast<int>(p));
        } else {
          map.AddObservation(point_ids[p], kf.id, static_cast<int>(p));
        }
      }
      map.UpdateCovisibility(kf.id);
    }
  }
  return map;
}

Eigen::Matrix<double, 6, 6> PriorInformation() {
  Eigen::Matrix<double, 6, 1> d;
  const double t = 1.0 / (kStructurePriorSigmaT * kStructurePriorSigmaT);
  const double r = 1.0 / (kStructurePriorSigmaR * kStructurePriorSigmaR);
  d << t, t, t, r, r, r;
  return d.asDiagonal();
}

TEST(StructureEdges, KeepTheKeyframeGraphConnectedWhenTheCovisibilitySplitsIt) {
  const ScalePyramid pyramid(8, 1.2);
  const Map map = TwoGroups(pyramid);
  ASSERT_EQ(map.keyframes().size(), 6u);
  const std::vector<StructureProblem::Edge> edges = StructureEdges(map, kIntrinsics, pyramid);
  std::map<KeyFrameId, KeyFrameId> root;
  for (const auto& [id, kf] : map.keyframes()) root[id] = id;
  std::function<KeyFrameId(KeyFrameId)> find = [&](KeyFrameId x) { return root[x] == x ? x : root[x] = find(root[x]); };
  std::set<std::pair<KeyFrameId, KeyFrameId>> pairs;
  for (const auto& e : edges) {
    EXPECT_TRUE(pairs.insert({e.i, e.j}).second) << "pair " << e.i << "-" << e.j << " twice";
    root[find(e.i)] = find(e.j);
  }
  for (const auto& [id, kf] : map.keyframes()) EXPECT_EQ(find(id), find(map.keyframes().begin()->first)) << id;
  // The link across the groups (the last keyframe of one to the first of the next) shares no
  // point: it carries the prior alone, at the current relative pose.
  const auto across = std::find_if(edges.begin(), edges.end(), [](const auto& e) { return e.i == 2 && e.j == 3; });
  ASSERT_NE(across, edges.end());
  EXPECT_TRUE(across->information.isApprox(PriorInformation(), 1e-12));
  EXPECT_TRUE(across->T_i_j.IsApprox(CameraAt(0.2) * CameraAt(0.3).Inverse(), 1e-12, 1e-12));
}

TEST(StructureEdges, AcrossAGapTheLinkHoldsTheMotionMeasuredThen) {
  // The second group started across a gap from keyframe 2: the odometry measured keyframe 3
  // 0.1 m on along x. Optimisations have since let the group sink 0.3 m. The link holds it to
  // the measurement, not to where it sank; a link naming a keyframe gone since falls back to
  // the current relative pose (as any link without one).
  const ScalePyramid pyramid(8, 1.2);
  Map map = TwoGroups(pyramid);
  const Pose measured = CameraAt(0.3) * CameraAt(0.2).Inverse();  // T_3_2 when keyframe 3 was made
  for (KeyFrameId id : {3, 4, 5}) {
    KeyFrame& kf = *map.keyframe(id);
    kf.T_c_w = kf.T_c_w * Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.0, 0.0, 0.3));  // 0.3 m lower
  }
  map.keyframe(3)->gap_link = std::make_pair(KeyFrameId{2}, measured);
  const auto across = [&] {
    const std::vector<StructureProblem::Edge> edges = StructureEdges(map, kIntrinsics, pyramid);
    return *std::find_if(edges.begin(), edges.end(), [](const auto& e) { return e.i == 2 && e.j == 3; });
  };
  EXPECT_TRUE(across().T_i_j.IsApprox(measured.Inverse(), 1e-12, 1e-12));
  map.keyframe(3)->gap_link = std::make_pair(KeyFrameId{99}, measured);
  const Pose current = map.keyframe(2)->T_c_w * map.keyframe(3)->T_c_w.Inverse();
  ASSERT_GT((current.translation() - measured.Inverse().translation()).norm(), 0.29);
  EXPECT_TRUE(across().T_i_j.IsApprox(current, 1e-12, 1e-12));
}

// Across a gap, dead-reckoned or bridged by the gyro, the link holds the motion measured then;
// without a gap link from this very keyframe, the current relative pose.
TEST(LinkMeasurement, TheMotionMeasuredAcrossTheGapOrTheCurrentRelativePose) {
  const auto camera = [](double x, double z) {
    return Pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(x, 0.0, z)).Inverse();
  };
  KeyFrame before, after;
  before.id = 7;
  after.id = 9;
  before.T_c_w = camera(1.0, 1.5);
  const Pose then = camera(1.5, 1.5);  // 0.5 m on, measured
  after.gap_link = std::make_pair(KeyFrameId{7}, then * before.T_c_w.Inverse());
  after.T_c_w = camera(1.6, 1.2);  // since then: 0.1 m further and 0.3 m lower
  for (const double propagated_sigma_m : {0.0, 0.25}) {
    after.propagated_sigma_m = propagated_sigma_m;
    EXPECT_TRUE(LinkMeasurement(before, after).IsApprox(before.T_c_w * then.Inverse(), 1e-12, 1e-12));
  }
  before.id = 8;  // the link is from another keyframe
  EXPECT_TRUE(LinkMeasurement(before, after).IsApprox(before.T_c_w * after.T_c_w.Inverse(), 1e-12, 1e-12));
}

TEST(StructureEdges, APairHoldsByThePriorAndItsPointsEachMeasurementCountedOnce) {
  const ScalePyramid pyramid(8, 1.2);
  const Map map = TwoGroups(pyramid);
  int checked = 0;
  for (const auto& e : StructureEdges(map, kIntrinsics, pyramid)) {
    if (e.i == 2 && e.j == 3) continue;
    // Within a group every keyframe pairs with both others, so each of its measurements is in
    // two pairs and counts half in each.
    const KeyFrame& kf_i = *map.keyframe(e.i);
    const KeyFrame& kf_j = *map.keyframe(e.j);
    std::vector<SharedPoint> shared;
    for (size_t f = 0; f < kf_i.points.size(); ++f) {
      shared.push_back({map.point(kf_i.points[f])->p_w, Measurement::Of(kf_i.features.keypoints[f]),
                        Measurement::Of(kf_j.features.keypoints[f]), 0.5, 0.5});
    }
    const Eigen::Matrix<double, 6, 6> expected =
        PriorInformation() + RelativePoseInformation(kf_i.T_c_w, kf_j.T_c_w, shared, kIntrinsics, pyramid);
    EXPECT_TRUE(e.information.isApprox(expected, 1e-9)) << e.i << "-" << e.j;
    ++checked;
  }
  EXPECT_EQ(checked, 6);  // three pairs in each group
}

}  // namespace
}  // namespace bimslam::slam
