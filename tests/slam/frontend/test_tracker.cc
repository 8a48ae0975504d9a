// The tracker's last pose follows the map when the mapper moves it between frames (local BA,
// the structural optimisation, a loop): the next frame is predicted in the map's new frame.
#include "tracker.h"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace bimslam::slam {
namespace {

const CameraModel kCamera = CameraModel::Pinhole(640, 480, 615.0, 615.0, 319.5, 239.5);

// 400 points 2-4 m ahead of the origin, each with its own descriptor.
struct Scene {
  std::vector<Eigen::Vector3d> points_w;
  std::vector<Descriptor> descriptors;
};

Scene RandomScene() {
  Scene s;
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> lateral(-1.5, 1.5), depth(2.0, 4.0);
  for (int i = 0; i < 400; ++i) {
    s.points_w.emplace_back(lateral(rng), 0.7 * lateral(rng), depth(rng));
    s.descriptors.push_back({rng(), rng(), rng(), rng()});
  }
  return s;
}

// What the camera at T_c_w sees of the scene: exact keypoints at octave 0, with depth.
Frame Seen(const Scene& scene, const Pose& T_c_w, std::int64_t t_ns, double baseline_m) {
  Frame f;
  f.t_ns = t_ns;
  for (size_t i = 0; i < scene.points_w.size(); ++i) {
    const Eigen::Vector3d p_c = T_c_w * scene.points_w[i];
    const Eigen::Vector2d uv(kCamera.fx * p_c.x() / p_c.z() + kCamera.cx, kCamera.fy * p_c.y() / p_c.z() + kCamera.cy);
    if (p_c.z() <= 0.0 || !kCamera.InImage(uv)) continue;
    Keypoint k;
    k.uv = k.uv_undistorted = uv;
    k.depth = p_c.z();
    k.u_right = uv.x() - baseline_m * kCamera.fx / p_c.z();
    f.features.keypoints.push_back(k);
    f.features.descriptors.push_back(scene.descriptors[i]);
  }
  f.features.grid = FeatureGrid(f.features.keypoints, 0.0, kCamera.width, 0.0, kCamera.height);
  return f;
}

// The map moved as the structural optimisation or a loop moves it: keyframes and points by
// T_new_old.
void MoveMap(Map& map, const Pose& T_new_old) {
  const Pose T_old_new = T_new_old.Inverse();
  for (const auto& entry : map.keyframes()) map.keyframe(entry.first)->T_c_w = entry.second.T_c_w * T_old_new;
  for (const auto& entry : map.points()) map.point(entry.first)->p_w = T_new_old * entry.second.p_w;
}

void ExpectSamePose(const Pose& a, const Pose& b, double tolerance_m) {
  EXPECT_LT((a.Inverse().translation() - b.Inverse().translation()).norm(), tolerance_m);
  EXPECT_LT(Eigen::AngleAxisd(a.quaternion() * b.quaternion().conjugate()).angle(), 1e-4);
}

class TrackerFollowsTheMap : public ::testing::Test {
 protected:
  TrackerFollowsTheMap() : pyramid_(8, 1.2), map_(pyramid_), tracker_(options_, walls_, kCamera, pyramid_) {}

  void SetUp() override {
    const TrackOutcome first = tracker_.Track(Seen(scene_, Pose(), 0, options_.virtual_baseline_m), map_, true);
    ASSERT_EQ(first.status, TrackStatus::kInitialised);
    ASSERT_EQ(map_.keyframes().size(), 1u);
  }

  // The map moved by 0.4 m and 3 degrees (what a structural solve after a loss can do).
  static Pose Moved() {
    return Pose(Eigen::Quaterniond(Eigen::AngleAxisd(3.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ())),
                Eigen::Vector3d(0.4, 0.0, 0.1));
  }

  TrackerOptions options_;
  WallsOptions walls_;
  ScalePyramid pyramid_;
  Map map_;
  Tracker tracker_;
  Scene scene_ = RandomScene();
};

TEST_F(TrackerFollowsTheMap, AMapMovedBetweenFramesMovesTheLastPose) {
  const Pose last = tracker_.ExpectedPose();
  MoveMap(map_, Moved());
  tracker_.FollowMap(map_);
  // The camera is where it was relative to the map: its pose in the moved map's frame.
  ExpectSamePose(tracker_.ExpectedPose(), last * Moved().Inverse(), 1e-9);

  // The next frame, 2 cm on, tracks in the moved frame.
  const Pose step(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.02, 0.0, 0.0));
  const TrackOutcome next =
      tracker_.Track(Seen(scene_, step * last, 66'666'667, options_.virtual_baseline_m), map_, true);
  ASSERT_EQ(next.status, TrackStatus::kTracked);
  ExpectSamePose(next.T_c_w, step * last * Moved().Inverse(), 1e-3);
}

TEST_F(TrackerFollowsTheMap, ACorrectionAlreadyAppliedIsNotAppliedTwice) {
  // A loop correction the tracker is told of (ApplyCorrection) and then sees in the map.
  const Pose last = tracker_.ExpectedPose();
  MoveMap(map_, Moved());
  tracker_.ApplyCorrection(Moved());
  tracker_.FollowMap(map_);
  ExpectSamePose(tracker_.ExpectedPose(), last * Moved().Inverse(), 1e-9);
}

TEST_F(TrackerFollowsTheMap, AMapNotMovedLeavesTheLastPoseBitIdentical) {
  const Pose last = tracker_.ExpectedPose();
  tracker_.FollowMap(map_);
  EXPECT_EQ(tracker_.ExpectedPose().quaternion().coeffs(), last.quaternion().coeffs());
  EXPECT_EQ(tracker_.ExpectedPose().translation(), last.translation());
}

}  // namespace
}  // namespace bimslam::slam
