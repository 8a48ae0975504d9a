// The loop closer on a synthetic walk: a camera circles inside a round room, facing its wall,
// and comes back to where it started with a known drift. Keyframes share points only with
// their near neighbours (as the tracker leaves them when drift hides the old points), so the
// revisit is not covisible with the start: the loop closer must find it, verify it in 3-D,
// and spread the drift over the walk. A revisit asking a correction far larger than drift
// (a look-alike room metres away) must be refused.
#include "loop/loop_closer.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <random>
#include <vector>

namespace bimslam::slam {
namespace {

constexpr double kPi = 3.14159265358979323846;
const PinholeIntrinsics kIntrinsics{400.0, 400.0, 320.0, 240.0, 0.075 * 400.0};
constexpr double kWidth = 640.0, kHeight = 480.0;
constexpr int kKeyFramesPerTurn = 36;  // one every 10 degrees, one a second
constexpr int kShareWindow = 4;        // keyframes this close in the walk share points

// The true camera at keyframe k: on a circle of radius 2 m, facing outwards, level (OpenCV
// camera frame: x right, y down, z forward; world z up).
Pose TrueT_w_c(int k) {
  const double a = 2.0 * kPi * k / kKeyFramesPerTurn;
  const Eigen::Vector3d forward(std::cos(a), std::sin(a), 0.0), down(0.0, 0.0, -1.0);
  Eigen::Matrix3d R;
  R.col(0) = down.cross(forward);
  R.col(1) = down;
  R.col(2) = forward;
  return Pose(R, 2.0 * forward);
}

// The round room's wall: radius 6 m, a point every degree at five heights, each with its own
// descriptor.
struct Room {
  std::vector<Eigen::Vector3d> p_w;
  std::vector<Descriptor> descriptors;
};
Room MakeRoom() {
  Room room;
  std::mt19937_64 rng(23);
  for (int degree = 0; degree < 360; ++degree) {
    const double a = degree * kPi / 180.0;
    for (int h = -2; h <= 2; ++h) {
      room.p_w.emplace_back(6.0 * std::cos(a), 6.0 * std::sin(a), 0.5 * h);
      room.descriptors.push_back({rng(), rng(), rng(), rng()});
    }
  }
  return room;
}

// The walk's map as a drifting tracker builds it: keyframe k placed at drift(k / 36) times its
// true pose, its points where its depth puts them from there.
class DriftingWalk {
 public:
  DriftingWalk(const Pose& drift_per_turn, const ScalePyramid& pyramid)
      : drift_(drift_per_turn),
        map_(pyramid),
        room_(MakeRoom()),
        point_of_(room_.p_w.size(), kNoId),
        made_at_(room_.p_w.size(), -1) {}

  // The estimate's drift at keyframe k (world frame): a share k / 36 of the drift per turn.
  Pose DriftAt(int k) const {
    Eigen::Matrix<double, 6, 1> xi = drift_.Log();
    xi *= static_cast<double>(k) / kKeyFramesPerTurn;
    return Pose::Exp(xi);
  }

  // From now on keyframes are placed in a frame `T` away (a new map after a loss, started where
  // the gyro carried the camera: its frame off the older map's by the gap's error).
  void SetFrame(const Pose& T) { frame_ = T; }

  KeyFrameId Add(int k) {
    const Pose T_c_w_true = TrueT_w_c(k).Inverse();
    const Pose T_w_c_estimate = frame_ * DriftAt(k) * TrueT_w_c(k);
    Features f;
    std::vector<int> seen;
    for (size_t j = 0; j < room_.p_w.size(); ++j) {
      const Eigen::Vector3d p_c = T_c_w_true * room_.p_w[j];
      if (p_c.z() < 0.5) continue;
      const double u = kIntrinsics.fx * p_c.x() / p_c.z() + kIntrinsics.cx;
      const double v = kIntrinsics.fy * p_c.y() / p_c.z() + kIntrinsics.cy;
      if (u < 0.0 || u >= kWidth || v < 0.0 || v >= kHeight) continue;
      Keypoint key;
      key.uv = key.uv_undistorted = Eigen::Vector2d(u, v);
      key.depth = p_c.z();
      key.u_right = u - kIntrinsics.baseline_fx / p_c.z();
      key.octave = 1;  // so that the points may be matched from a little farther than first seen
      f.keypoints.push_back(key);
      f.descriptors.push_back(room_.descriptors[j]);
      seen.push_back(static_cast<int>(j));
    }
    f.grid = FeatureGrid(f.keypoints, 0.0, kWidth, 0.0, kHeight);
    const Features features = f;
    KeyFrame& kf =
        map_.AddKeyFrame(static_cast<std::int64_t>(k) * 1'000'000'000, T_w_c_estimate.Inverse(), std::move(f));
    const KeyFrameId id = kf.id;
    kf.parent = k > 0 ? id - 1 : kNoId;
    for (int i = 0; i < static_cast<int>(seen.size()); ++i) {
      const int j = seen[i];
      if (point_of_[j] != kNoId && map_.point(point_of_[j]) && k - made_at_[j] <= kShareWindow) {
        map_.AddObservation(point_of_[j], id, i);
        map_.UpdatePointDescription(point_of_[j]);
      } else {
        const Keypoint& key = features.keypoints[i];
        const Eigen::Vector3d p_c((key.uv.x() - kIntrinsics.cx) / kIntrinsics.fx * key.depth,
                                  (key.uv.y() - kIntrinsics.cy) / kIntrinsics.fy * key.depth, key.depth);
        point_of_[j] = map_.AddPoint(T_w_c_estimate * p_c, id, i);
        made_at_[j] = k;
      }
    }
    map_.UpdateCovisibility(id);
    return id;
  }

  Map& map() { return map_; }
  // The room point a map point stands for (every observation of it has the point's descriptor).
  Eigen::Vector3d TruePoint(const MapPoint& p) const {
    for (size_t j = 0; j < room_.descriptors.size(); ++j) {
      if (room_.descriptors[j] == p.descriptor) return room_.p_w[j];
    }
    return Eigen::Vector3d::Constant(1e9);
  }

 private:
  Pose drift_;
  Pose frame_;
  Map map_;
  Room room_;
  std::vector<PointId> point_of_;
  std::vector<int> made_at_;
};

// Walks until the loop closer accepts a loop (or a turn and a quarter); returns the keyframe
// at which it did (-1: none).
int WalkUntilLoop(DriftingWalk* walk, LoopCloser* closer, std::mutex* mutex, int* corrections) {
  for (int k = 0; k < kKeyFramesPerTurn + kKeyFramesPerTurn / 4; ++k) {
    const KeyFrameId id = walk->Add(k);
    if (closer->Process(id, walk->map(), *mutex, [&](const LoopCorrection&) { ++*corrections; })) return k;
  }
  return -1;
}

Pose Drift(double x, double y, double yaw_deg) {
  return Pose(Eigen::AngleAxisd(yaw_deg * kPi / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
              Eigen::Vector3d(x, y, 0.0));
}

TEST(LoopCloser, FindsTheRevisitAndSpreadsTheDriftOverTheWalk) {
  const ScalePyramid pyramid(8, 1.2);
  // 0.4 m and 2 degrees per turn: about what the orb mode drifts over a 12 m loop.
  DriftingWalk walk(Drift(0.3, 0.25, 2.0), pyramid);
  LoopCloser closer(LoopOptions{}, kIntrinsics, pyramid, 1);
  std::mutex mutex;
  int corrections = 0;
  const int k = WalkUntilLoop(&walk, &closer, &mutex, &corrections);
  ASSERT_GE(k, kKeyFramesPerTurn - kShareWindow) << "the revisit must be recognised";
  EXPECT_GE(corrections, 1);
  const LoopReport report = closer.Report();
  EXPECT_EQ(report.accepted, 1);
  EXPECT_GE(report.verified, 1);
  EXPECT_GE(report.detected, 1);
  ASSERT_EQ(report.loops.size(), 1u);
  const LoopRecord& loop = report.loops[0];
  EXPECT_EQ(loop.t_ns, static_cast<std::int64_t>(k) * 1'000'000'000);
  // The candidate is older than min_age_s and was seen from near the same place.
  const int loop_k = static_cast<int>(loop.loop_t_ns / 1'000'000'000);
  EXPECT_LE(loop_k, k - 20);
  // Noise-free depth: the measured relative pose is the true one up to the solver's precision.
  const Pose T_true = TrueT_w_c(loop_k).Inverse() * TrueT_w_c(k);
  EXPECT_LT((loop.T_loop_current.translation() - T_true.translation()).norm(), 1e-6);
  EXPECT_LT(loop.T_loop_current.quaternion().angularDistance(T_true.quaternion()), 1e-6);

  // Before, each keyframe was off by its share of the drift (~0.37 m at the loop). The loop
  // edge is as stiff as one step of the walk, so least squares leaves it about 1 / (steps
  // around the loop) of the error, 3 % here: the keyframes at the loop are within a tenth of
  // the drift. Along the walk the least-squares spread is not the linear drift (turning a link
  // is cheaper than shifting it, for its lever arm), but it must take most of the error away.
  const double drift_at_loop = walk.DriftAt(k).translation().norm();
  EXPECT_GT(drift_at_loop, 0.3);
  const Map& map = walk.map();
  for (KeyFrameId id : {static_cast<KeyFrameId>(loop_k), static_cast<KeyFrameId>(k)}) {
    const KeyFrame& kf = *map.keyframe(id);
    EXPECT_LT((kf.Centre() - TrueT_w_c(static_cast<int>(id)).translation()).norm(), 0.1 * drift_at_loop) << id;
  }
  double before = 0.0, after = 0.0;
  for (const auto& [id, kf] : map.keyframes()) {
    const Eigen::Vector3d truth = TrueT_w_c(static_cast<int>(id)).translation();
    before +=
        ((walk.DriftAt(static_cast<int>(id)) * TrueT_w_c(static_cast<int>(id))).translation() - truth).squaredNorm();
    after += (kf.Centre() - truth).squaredNorm();
  }
  EXPECT_LT(after, 0.5 * 0.5 * before) << "the RMS keyframe error at least halves";
  // The map's points moved with their keyframes: the current keyframe's points made from it or
  // from the loop keyframe (fused into it) are where the room is, to the keyframes' error
  // (their few centimetres, plus their residual turn at the points' 4-6 m).
  const KeyFrame& current = *map.keyframe(k);
  int points = 0, from_loop = 0;
  for (PointId id : current.points) {
    const MapPoint* p = id == kNoId ? nullptr : map.point(id);
    if (!p || (p->reference_keyframe != k && p->reference_keyframe != loop_k)) continue;
    EXPECT_LT((p->p_w - walk.TruePoint(*p)).norm(), 0.15 * drift_at_loop) << "point " << id;
    ++points;
    if (p->reference_keyframe == loop_k) ++from_loop;
  }
  EXPECT_GT(from_loop, 50);
  EXPECT_GT(points, 100);
  // The duplicated points across the loop were fused: the current keyframe now shares points
  // with the loop keyframe.
  EXPECT_GT(report.points_fused, 50);
  EXPECT_TRUE(current.covisibility.count(loop_k)) << "the loop keyframe is covisible after fusion";
}

TEST(LoopCloser, RefusesARevisitThatAsksMoreThanDrift) {
  // The same walk recognised 3 m away (a look-alike room): the geometric check agrees (the
  // geometry is the same), but a correction of 3 m after a 12 m walk is not drift
  // (LoopOptions::max_drift_ratio 0.1 of the path plus 0.3 m).
  const ScalePyramid pyramid(8, 1.2);
  DriftingWalk walk(Drift(3.0, 0.0, 0.0), pyramid);
  LoopCloser closer(LoopOptions{}, kIntrinsics, pyramid, 1);
  std::mutex mutex;
  int corrections = 0;
  EXPECT_EQ(WalkUntilLoop(&walk, &closer, &mutex, &corrections), -1);
  const LoopReport report = closer.Report();
  EXPECT_GE(report.verified, 1);
  EXPECT_EQ(report.accepted, 0);
  EXPECT_EQ(corrections, 0);
  ASSERT_FALSE(report.refused.empty());
  EXPECT_NEAR(report.refused[0].correction_m, 3.0, 0.5) << "the refused loop asked the look-alike's 3 m";
  // Nothing moved: the keyframes are where the drifting walk put them.
  for (const auto& [id, kf] : walk.map().keyframes()) {
    const Pose expected = (walk.DriftAt(static_cast<int>(id)) * TrueT_w_c(static_cast<int>(id))).Inverse();
    EXPECT_TRUE(kf.T_c_w.IsApprox(expected, 1e-12)) << "keyframe " << id;
  }
}

TEST(LoopCloser, AcceptsWhatALossOnTheWayLeftUnknown) {
  // The same 3 m correction after the same walk, but a quarter of the way round tracking was
  // lost and a keyframe started where the gyro carried the camera, its translation known only
  // to 3.5 m (KeyFrame::propagated_sigma_m): the map may be that far off, and the loop is taken.
  // Without the loss (RefusesARevisitThatAsksMoreThanDrift) the same loop is refused.
  const ScalePyramid pyramid(8, 1.2);
  for (const double sigma_m : {0.0, 3.5}) {
    DriftingWalk walk(Drift(3.0, 0.0, 0.0), pyramid);
    LoopCloser closer(LoopOptions{}, kIntrinsics, pyramid, 1);
    std::mutex mutex;
    int corrections = 0, k = 0;
    for (; k < kKeyFramesPerTurn + kKeyFramesPerTurn / 4; ++k) {
      const KeyFrameId id = walk.Add(k);
      if (k == kKeyFramesPerTurn / 4) walk.map().keyframe(id)->propagated_sigma_m = sigma_m;
      if (closer.Process(id, walk.map(), mutex, [&](const LoopCorrection&) { ++corrections; })) break;
    }
    const LoopReport report = closer.Report();
    EXPECT_GE(report.verified, 1) << sigma_m;
    EXPECT_EQ(report.accepted, sigma_m > 0.0 ? 1 : 0) << sigma_m;
    EXPECT_EQ(corrections > 0, sigma_m > 0.0) << sigma_m;
    const std::vector<LoopRecord>& asked = sigma_m > 0.0 ? report.loops : report.refused;
    ASSERT_FALSE(asked.empty()) << sigma_m;
    EXPECT_NEAR(asked[0].correction_m, 3.0, 0.5) << sigma_m;
  }
}

TEST(LoopCloser, SameWalkGivesTheSameCorrection) {
  const ScalePyramid pyramid(8, 1.2);
  std::vector<Pose> poses[2];
  for (auto& out : poses) {
    DriftingWalk walk(Drift(0.3, 0.25, 2.0), pyramid);
    LoopCloser closer(LoopOptions{}, kIntrinsics, pyramid, 1);
    std::mutex mutex;
    int corrections = 0;
    ASSERT_GE(WalkUntilLoop(&walk, &closer, &mutex, &corrections), 0);
    for (const auto& [id, kf] : walk.map().keyframes()) out.push_back(kf.T_c_w);
  }
  ASSERT_EQ(poses[0].size(), poses[1].size());
  for (size_t i = 0; i < poses[0].size(); ++i) {
    EXPECT_EQ(poses[0][i].translation(), poses[1][i].translation());
    EXPECT_EQ(poses[0][i].quaternion().coeffs(), poses[1][i].quaternion().coeffs());
  }
}

// A map ends after the first third of the turn (a loss); after a gap of 80 degrees (nothing
// seen then is in either map) a new map goes on round the room in a frame off the first by the
// gap's error, and comes back to where the first began.
struct TwoMaps {
  explicit TwoMaps(const Pose& gap, const ScalePyramid& pyramid)
      : walk(Pose(), pyramid), closer(LoopOptions{}, kIntrinsics, pyramid, 1) {
    for (int k = 0; k < kFirstMapKeyFrames; ++k) walk.Add(k);
    std::lock_guard<std::mutex> lock(mutex);
    closer.Archive(walk.map(), 0);
    atlas.emplace(0, walk.map());
    walk.map().Clear();
    closer.Reset();
    walk.SetFrame(gap);
  }
  // Walks the second map until a merge (or a turn and a quarter); the keyframe index, -1: none.
  int WalkUntilMerge(const std::vector<double>& reach) {
    for (int k = kSecondMapStart; k < kKeyFramesPerTurn + kKeyFramesPerTurn / 4; ++k) {
      const KeyFrameId id = walk.Add(k);
      if (closer.Process(id, walk.map(), mutex)) return -2;  // no loop inside the second map
      if (closer.Merge(id, walk.map(), 1, atlas, reach, mutex, [&](const MergeOutcome& m) { merged.push_back(m); }))
        return k;
    }
    return -1;
  }
  static constexpr int kFirstMapKeyFrames = 12;
  static constexpr int kSecondMapStart = 20;
  DriftingWalk walk;
  LoopCloser closer;
  std::mutex mutex;
  Atlas atlas;
  std::vector<MergeOutcome> merged;
};

TEST(LoopCloser, MergesAnOlderMapWhoseStartItRecognises) {
  const ScalePyramid pyramid(8, 1.2);
  // The gap left the new map 0.25 m and 3 degrees off the old one: within the gyro's reach.
  const Pose gap = Drift(0.2, -0.15, 3.0);
  TwoMaps maps(gap, pyramid);
  const int k = maps.WalkUntilMerge({0.0, 0.5});
  ASSERT_GE(k, kKeyFramesPerTurn - kShareWindow) << "the first map's start must be recognised";
  ASSERT_EQ(maps.merged.size(), 1u);
  EXPECT_EQ(maps.merged[0].merged, 0);
  EXPECT_TRUE(maps.atlas.empty()) << "the older map is in the current one now";
  // Noise-free depth, no drift within either map: the older map moved exactly by the gap.
  EXPECT_TRUE(maps.merged[0].T_current_merged.IsApprox(gap, 1e-6));
  const LoopReport report = maps.closer.Report();
  ASSERT_EQ(report.merges.size(), 1u);
  EXPECT_EQ(report.merges[0].merged_map, 0);
  EXPECT_EQ(report.merge_verified, 1);
  const int old_k = static_cast<int>(report.merges[0].loop_t_ns / 1'000'000'000);
  EXPECT_LT(old_k, TwoMaps::kFirstMapKeyFrames);
  const Pose T_true = TrueT_w_c(old_k).Inverse() * TrueT_w_c(k);
  EXPECT_LT((report.merges[0].T_loop_current.translation() - T_true.translation()).norm(), 1e-6);
  const Map& map = maps.walk.map();
  const KeyFrame& current = map.keyframes().rbegin()->second;  // the last made
  EXPECT_EQ(current.t_ns, static_cast<std::int64_t>(k) * 1'000'000'000);
  EXPECT_NEAR(report.merges[0].correction_m, (gap.Inverse() * current.Centre() - current.Centre()).norm(), 1e-6);
  // Every keyframe of both maps is in one map, in the current map's frame: where the gap put it.
  ASSERT_EQ(map.keyframes().size(),
            static_cast<size_t>(TwoMaps::kFirstMapKeyFrames + k + 1 - TwoMaps::kSecondMapStart));
  for (const auto& [id, kf] : map.keyframes()) {
    const Eigen::Vector3d expected = (gap * TrueT_w_c(static_cast<int>(kf.t_ns / 1'000'000'000))).translation();
    EXPECT_LT((kf.Centre() - expected).norm(), 1e-6) << "keyframe " << id;
  }
  for (const auto& [id, p] : map.points()) {
    EXPECT_LT((p.p_w - gap * maps.walk.TruePoint(p)).norm(), 1e-6) << "point " << id;
  }
  // The duplicated points across the weld were fused: the two maps are linked.
  EXPECT_GT(report.points_fused, 50);
  EXPECT_TRUE(current.covisibility.count(old_k)) << "the older map's keyframe is covisible after fusion";
}

TEST(LoopCloser, RefusesAMergeThatAsksMoreThanTheGapsReach) {
  // The same return seen 3 m off (a look-alike room), after a gap whose reach is 0.5 m: the
  // check agrees, the drift bound does not.
  const ScalePyramid pyramid(8, 1.2);
  TwoMaps maps(Drift(3.0, 0.0, 0.0), pyramid);
  EXPECT_EQ(maps.WalkUntilMerge({0.0, 0.5}), -1);
  EXPECT_TRUE(maps.merged.empty());
  ASSERT_EQ(maps.atlas.size(), 1u);
  const LoopReport report = maps.closer.Report();
  EXPECT_TRUE(report.merges.empty());
  ASSERT_FALSE(report.refused_merges.empty());
  EXPECT_NEAR(report.refused_merges[0].correction_m, 3.0, 1e-6);
  // With a gap the gyro did not carry (infinite reach) the same place is merged.
  TwoMaps unbounded(Drift(3.0, 0.0, 0.0), pyramid);
  EXPECT_GE(unbounded.WalkUntilMerge({0.0, std::numeric_limits<double>::infinity()}), 0);
}

TEST(LoopOptions, ListsEveryProblem) {
  LoopOptions o;
  EXPECT_TRUE(o.Validate().empty());
  o.consistency = 0;
  o.merge_min_hypothesis_inliers = 25;  // more than the 20 matches it is drawn from
  o.guided_radius_px = 0.0;
  o.max_drift_ratio = -1.0;
  const std::vector<std::string> problems = o.Validate();
  ASSERT_EQ(problems.size(), 4u);
  EXPECT_NE(problems[0].find("consistency"), std::string::npos);
  EXPECT_NE(problems[1].find("merge_min_matches"), std::string::npos);
  EXPECT_NE(problems[2].find("guided_radius_px"), std::string::npos);
  EXPECT_NE(problems[3].find("max_drift_ratio"), std::string::npos);
}

}  // namespace
}  // namespace bimslam::slam
