// The map's invariants: keyframe.points and point.observations agree both ways after every
// operation, covisibility is symmetric, and an erased keyframe's pose follows its parents.
#include "bimslam/slam/map.h"

#include <gtest/gtest.h>

#include <map>
#include <random>

namespace bimslam::slam {
namespace {

// n keypoints with random descriptors, at octave 0, spread over a 640x480 image.
Features RandomFeatures(int n, std::mt19937_64& rng) {
  Features f;
  std::uniform_real_distribution<double> u(0.0, 640.0), v(0.0, 480.0);
  for (int i = 0; i < n; ++i) {
    Keypoint k;
    k.uv = k.uv_undistorted = Eigen::Vector2d(u(rng), v(rng));
    if (i % 2 == 0) {
      k.depth = 2.0;
      k.u_right = k.uv.x() - 20.0;
    }
    f.keypoints.push_back(k);
    f.descriptors.push_back({rng(), rng(), rng(), rng()});
  }
  return f;
}

Pose CameraAt(double x) { return Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-x, 0.0, 0.0)); }

// Every keyframe's feature that names a point is one of that point's observations, and every
// observation names a keyframe whose feature names the point; no point is left unobserved.
void ExpectConsistent(const Map& map) {
  for (const auto& [kf_id, kf] : map.keyframes()) {
    ASSERT_EQ(kf.points.size(), kf.features.size());
    for (int i = 0; i < static_cast<int>(kf.points.size()); ++i) {
      if (kf.points[i] == kNoId) continue;
      const MapPoint* p = map.point(kf.points[i]);
      ASSERT_NE(p, nullptr) << "keyframe " << kf_id << " feature " << i << " names erased point " << kf.points[i];
      const auto it = p->observations.find(kf_id);
      ASSERT_NE(it, p->observations.end()) << "point " << p->id << " misses keyframe " << kf_id;
      EXPECT_EQ(it->second, i);
    }
    for (const auto& [other, weight] : kf.covisibility) {
      const KeyFrame* o = map.keyframe(other);
      ASSERT_NE(o, nullptr) << "keyframe " << kf_id << " covisible with erased " << other;
      const auto back = o->covisibility.find(kf_id);
      ASSERT_NE(back, o->covisibility.end()) << other << " -> " << kf_id << " missing";
      EXPECT_EQ(back->second, weight);
    }
  }
  for (const auto& [point_id, p] : map.points()) {
    EXPECT_EQ(p.id, point_id);
    EXPECT_FALSE(p.observations.empty()) << "point " << point_id << " has no observations";
    for (const auto& [kf_id, feature] : p.observations) {
      const KeyFrame* kf = map.keyframe(kf_id);
      ASSERT_NE(kf, nullptr) << "point " << point_id << " observed by erased keyframe " << kf_id;
      EXPECT_EQ(kf->points[feature], point_id) << "keyframe " << kf_id << " feature " << feature;
    }
    EXPECT_NE(p.observations.count(p.reference_keyframe), 0u) << "point " << point_id;
  }
}

// Keyframes 0..kfs-1 along x, each seeing the same `points` points at features 0..points-1.
Map SharedView(int kfs, int points, std::mt19937_64& rng) {
  Map map(ScalePyramid(8, 1.2));
  for (int k = 0; k < kfs; ++k) map.AddKeyFrame(k * 100, CameraAt(0.1 * k), RandomFeatures(points + 20, rng));
  for (int i = 0; i < points; ++i) {
    const PointId id = map.AddPoint(Eigen::Vector3d(0.01 * i, 0.0, 3.0), 0, i);
    for (int k = 1; k < kfs; ++k) map.AddObservation(id, k, i);
  }
  for (int k = 0; k < kfs; ++k) map.UpdateCovisibility(k);
  return map;
}

TEST(Map, EachOperationKeepsBothDirectionsConsistent) {
  std::mt19937_64 rng(31);
  Map map = SharedView(4, 30, rng);
  ExpectConsistent(map);
  EXPECT_EQ(map.points().size(), 30u);
  EXPECT_EQ(map.point(0)->observations.size(), 4u);

  map.EraseObservation(0, 2);
  EXPECT_EQ(map.keyframe(2)->points[0], kNoId);
  EXPECT_EQ(map.point(0)->observations.size(), 3u);
  ExpectConsistent(map);

  map.ErasePoint(1);
  EXPECT_EQ(map.point(1), nullptr);
  for (const auto& [id, kf] : map.keyframes()) EXPECT_EQ(kf.points[1], kNoId);
  ExpectConsistent(map);

  // A point observed in keyframes 0 and 1 only, replaced by point 2 (seen by all four): keyframe
  // 0's and 1's features of the old point are dropped (they already see point 2), none added.
  const PointId lone = map.AddPoint(Eigen::Vector3d(1, 0, 3), 0, 35);
  map.AddObservation(lone, 1, 36);
  map.ReplacePoint(lone, 2);
  EXPECT_EQ(map.point(lone), nullptr);
  EXPECT_EQ(map.keyframe(0)->points[35], kNoId);
  EXPECT_EQ(map.keyframe(1)->points[36], kNoId);
  ExpectConsistent(map);
  // Replacing into a point that misses a keyframe moves that observation over.
  map.EraseObservation(3, 3);
  const PointId other = map.AddPoint(Eigen::Vector3d(1, 0, 3), 3, 40);
  map.ReplacePoint(other, 3);
  EXPECT_EQ(map.point(3)->observations.at(3), 40);
  EXPECT_EQ(map.keyframe(3)->points[40], 3);
  ExpectConsistent(map);

  // The same point at another feature of a keyframe that sees it: the old feature is freed.
  map.AddObservation(4, 1, 45);
  EXPECT_EQ(map.keyframe(1)->points[4], kNoId);
  EXPECT_EQ(map.keyframe(1)->points[45], 4);
  ExpectConsistent(map);

  // A feature that held another point moves to the new one; the old point loses it.
  map.AddObservation(5, 2, 6);
  EXPECT_EQ(map.keyframe(2)->points[6], 5);
  EXPECT_EQ(map.point(6)->observations.count(2), 0u);
  ExpectConsistent(map);

  map.EraseKeyFrame(1);
  EXPECT_EQ(map.keyframe(1), nullptr);
  ExpectConsistent(map);

  // The last observation gone, the point goes too.
  const PointId single = map.AddPoint(Eigen::Vector3d(0, 0, 2), 3, 47);
  map.EraseObservation(single, 3);
  EXPECT_EQ(map.point(single), nullptr);
  ExpectConsistent(map);
}

TEST(Map, MovingTheReferenceObservationKeepsThePointDescribable) {
  std::mt19937_64 rng(32);
  Map map = SharedView(3, 20, rng);
  // Point 0 has keyframe 0 as reference; its feature there moves to point 1.
  ASSERT_EQ(map.point(0)->reference_keyframe, 0);
  map.AddObservation(1, 0, 0);
  ExpectConsistent(map);
  map.UpdatePointDescription(0);  // must not look up the lost observation
  // A point whose only observation moves away is gone.
  const PointId lone = map.AddPoint(Eigen::Vector3d(0, 0, 2), 2, 25);
  map.AddObservation(2, 2, 25);
  EXPECT_EQ(map.point(lone), nullptr);
  ExpectConsistent(map);
}

TEST(Map, RandomOperationsKeepTheInvariants) {
  std::mt19937_64 rng(33);
  Map map = SharedView(6, 40, rng);
  std::uniform_int_distribution<int> op(0, 6), feature(0, 59);
  for (int step = 0; step < 600; ++step) {
    std::vector<KeyFrameId> kfs;
    for (const auto& [id, kf] : map.keyframes()) kfs.push_back(id);
    std::vector<PointId> points;
    for (const auto& [id, p] : map.points()) points.push_back(id);
    if (kfs.size() < 2 || points.size() < 2) break;
    const KeyFrameId kf = kfs[rng() % kfs.size()];
    const PointId a = points[rng() % points.size()], b = points[rng() % points.size()];
    switch (op(rng)) {
      case 0:
        map.AddObservation(a, kf, feature(rng));
        break;
      case 1:
        map.EraseObservation(a, kf);
        break;
      case 2:
        if (step % 5 == 0) map.ErasePoint(a);
        break;
      case 3:
        map.ReplacePoint(a, b);
        break;
      case 4:
        map.AddPoint(Eigen::Vector3d(0, 0, 2), kf, feature(rng));
        break;
      case 5:
        map.UpdateCovisibility(kf);
        break;
      case 6:
        if (step % 40 == 0 && kf != kfs.front()) map.EraseKeyFrame(kf);
        break;
    }
    ExpectConsistent(map);
    if (::testing::Test::HasFailure()) {
      ADD_FAILURE() << "after step " << step;
      return;
    }
    for (const auto& [id, p] : map.points()) map.UpdatePointDescription(id);
  }
}

TEST(Map, CovisibilityIsSymmetricAndCountsSharedPoints) {
  std::mt19937_64 rng(34);
  Map map = SharedView(3, 30, rng);
  for (KeyFrameId a = 0; a < 3; ++a) {
    for (KeyFrameId b = 0; b < 3; ++b) {
      if (a == b) continue;
      EXPECT_EQ(map.keyframe(a)->covisibility.at(b), 30);
    }
  }
  // Fewer than 15 shared points: only the best neighbour is kept as an edge.
  KeyFrame& lone = map.AddKeyFrame(400, CameraAt(0.5), RandomFeatures(30, rng));
  const KeyFrameId lone_id = lone.id;
  for (int i = 0; i < 10; ++i) map.AddObservation(i, lone_id, i);
  for (int i = 10; i < 14; ++i) map.AddObservation(i + 10, lone_id, i);
  map.UpdateCovisibility(lone_id);
  ExpectConsistent(map);
  EXPECT_EQ(map.keyframe(lone_id)->covisibility.size(), 1u);
  EXPECT_EQ(map.BestCovisible(0, 10).size(), 3u);
  EXPECT_EQ(map.BestCovisible(0, 1), std::vector<KeyFrameId>{1});  // ties by id
  map.EraseKeyFrame(1);
  ExpectConsistent(map);
  EXPECT_EQ(map.keyframe(0)->covisibility.count(1), 0u);
}

// A map's first keyframe has no parent. Once it may be culled (a merge puts an older map's
// keyframes before it), its frames and its children's must still follow later corrections of
// the map: its chain goes on through the keyframe sharing most points with it.
TEST(Map, AnErasedFirstKeyFrameStillFollowsTheMap) {
  std::mt19937_64 rng(36);
  Map map = SharedView(4, 30, rng);
  ASSERT_EQ(map.keyframe(0)->parent, kNoId);
  ASSERT_EQ(map.keyframe(2)->parent, 0);
  const Pose T_0_w = map.keyframe(0)->T_c_w, T_2_w = map.keyframe(2)->T_c_w;
  map.EraseKeyFrame(2);  // chains to 0
  map.EraseKeyFrame(0);  // no parent: chains to its best covisible keyframe
  // A loop correction moves the whole map (every keyframe left) by the same T_w_old_new.
  const Pose T_old_new = Pose::Exp((Pose::Vector6() << 1.5, -0.4, 0.0, 0.0, 0.0, 0.9).finished());
  for (const auto& [id, kf] : map.keyframes()) map.keyframe(id)->T_c_w = kf.T_c_w * T_old_new.Inverse();
  ASSERT_TRUE(map.KeyFramePose(0) && map.KeyFramePose(2));
  EXPECT_TRUE(map.KeyFramePose(0)->IsApprox(T_0_w * T_old_new.Inverse(), 1e-12, 1e-12));
  EXPECT_TRUE(map.KeyFramePose(2)->IsApprox(T_2_w * T_old_new.Inverse(), 1e-12, 1e-12));
}

TEST(Map, AnErasedKeyFramesPoseFollowsItsParents) {
  std::mt19937_64 rng(35);
  Map map = SharedView(4, 30, rng);
  // Parents by covisibility: 1 -> 0, 2 -> 0 (ties go to the lowest id), 3 -> 0.
  ASSERT_EQ(map.keyframe(0)->parent, kNoId);
  ASSERT_EQ(map.keyframe(2)->parent, 0);
  const Pose T_2_w = map.keyframe(2)->T_c_w;
  // A frame tracked against keyframe 2 keeps its pose relative to it.
  const Pose T_frame_w = Pose::Exp((Pose::Vector6() << 0.21, 0.0, 0.05, 0.0, 0.02, 0.0).finished());
  const Pose T_frame_2 = T_frame_w * T_2_w.Inverse();

  map.EraseKeyFrame(2);
  ASSERT_EQ(map.keyframe(2), nullptr);
  ASSERT_TRUE(map.KeyFramePose(2));
  EXPECT_TRUE(map.KeyFramePose(2)->IsApprox(T_2_w, 1e-12, 1e-12));
  EXPECT_TRUE((T_frame_2 * *map.KeyFramePose(2)).IsApprox(T_frame_w, 1e-12, 1e-12));

  // A bundle adjustment moves the parent: the erased keyframe and the frame move with it.
  const Pose delta = Pose::Exp((Pose::Vector6() << 0.0, 0.1, 0.0, 0.05, 0.0, 0.0).finished());
  map.keyframe(0)->T_c_w = map.keyframe(0)->T_c_w * delta;
  const Pose expected = T_2_w * delta;
  EXPECT_TRUE(map.KeyFramePose(2)->IsApprox(expected, 1e-12, 1e-12));

  // Erasing the parent too: the chain goes on through it.
  map.EraseKeyFrame(0);
  EXPECT_TRUE(map.KeyFramePose(2)->IsApprox(expected, 1e-12, 1e-12));
  EXPECT_TRUE(map.KeyFramePose(0)->IsApprox(CameraAt(0.0) * delta, 1e-12, 1e-12));
  EXPECT_FALSE(map.KeyFramePose(99));
  // Children of an erased keyframe find a new parent that still exists.
  for (const auto& [id, kf] : map.keyframes()) {
    if (kf.parent != kNoId) {
      EXPECT_NE(map.keyframe(kf.parent), nullptr) << id;
    }
  }
  ExpectConsistent(map);
}

// A map archived after a loss, absorbed later by the map that followed it: everything it held
// comes over, moved into the new map's frame, erased keyframes' poses included; ids never clash
// because the map that followed kept counting after Clear.
TEST(Map, AbsorbedMapComesOverWholeInTheNewFrame) {
  std::mt19937_64 rng(37);
  Map map = SharedView(4, 30, rng);
  map.EraseKeyFrame(3);  // its parent is keyframe 0: its pose follows it
  const Pose T_3_w = *map.KeyFramePose(3);
  MapWall wall;
  wall.id = map.NextWallId();
  wall.plane_w = Plane::FromPointNormal(Eigen::Vector3d(2.0, 0.0, 0.0), Eigen::Vector3d::UnitX());
  wall.anchor_w = Eigen::Vector3d(2.0, 0.5, 1.0);
  wall.along_min = -0.5;
  wall.along_max = 1.5;
  map.walls()[wall.id] = wall;
  const Map old = map;
  map.Clear();
  // The new map: one keyframe seeing one point; its ids follow the old map's.
  const KeyFrameId kf = map.AddKeyFrame(1000, CameraAt(1.0), RandomFeatures(5, rng)).id;
  const PointId point = map.AddPoint(Eigen::Vector3d(1.0, 0.0, 3.0), kf, 0);
  EXPECT_EQ(kf, 4);
  EXPECT_EQ(point, 30);
  EXPECT_EQ(map.NextWallId(), wall.id + 1);

  const Pose T_new_old = Pose::Exp((Pose::Vector6() << 0.3, -0.2, 0.05, 0.0, 0.0, 0.2).finished());
  Map absorbed = old;
  map.Absorb(std::move(absorbed), T_new_old);
  EXPECT_TRUE(absorbed.keyframes().empty() && absorbed.points().empty() && absorbed.walls().empty());
  EXPECT_EQ(map.keyframes().size(), old.keyframes().size() + 1);
  EXPECT_EQ(map.points().size(), old.points().size() + 1);
  for (const auto& [id, before] : old.keyframes()) {
    EXPECT_TRUE(map.keyframe(id)->T_c_w.IsApprox(before.T_c_w * T_new_old.Inverse(), 1e-12, 1e-12)) << id;
    EXPECT_EQ(map.keyframe(id)->covisibility, before.covisibility);
  }
  for (const auto& [id, before] : old.points()) {
    EXPECT_LT((map.point(id)->p_w - T_new_old * before.p_w).norm(), 1e-12) << id;
    EXPECT_LT((map.point(id)->view_direction_w - T_new_old.rotation() * before.view_direction_w).norm(), 1e-12);
    EXPECT_EQ(map.point(id)->observations, before.observations);
  }
  ASSERT_TRUE(map.KeyFramePose(3));
  EXPECT_TRUE(map.KeyFramePose(3)->IsApprox(T_3_w * T_new_old.Inverse(), 1e-12, 1e-12));
  EXPECT_TRUE(map.keyframe(kf)->T_c_w.IsApprox(CameraAt(1.0), 1e-12, 1e-12)) << "the new map's own stay";
  ASSERT_EQ(map.walls().count(wall.id), 1u);
  const MapWall& moved = map.walls().at(wall.id);
  EXPECT_LT(std::abs(moved.plane_w.SignedDistance(T_new_old * Eigen::Vector3d(2.0, 0.7, 0.3))), 1e-12);
  EXPECT_NEAR(moved.Length(), wall.Length(), 1e-12);
  EXPECT_EQ(map.NextWallId(), wall.id + 2);
  ExpectConsistent(map);
}

// Four keyframes that all share every point (equal covisibility, ties to the lowest id) erased
// oldest first: each child must take an older parent, never the newer keyframe it shares the
// most with, or the parents turn into a cycle and an erased keyframe's pose never resolves.
TEST(Map, ErasingKeyFramesNeverMakesAParentNewerThanItsChild) {
  std::mt19937_64 rng(36);
  Map map = SharedView(4, 30, rng);
  std::map<KeyFrameId, Pose> at_erase;
  for (KeyFrameId erased = 0; erased < 4; ++erased) {
    at_erase[erased] = map.keyframe(erased)->T_c_w;
    map.EraseKeyFrame(erased);
    for (const auto& [id, kf] : map.keyframes()) {
      ASSERT_TRUE(kf.parent == kNoId || kf.parent < id) << "keyframe " << id << " has parent " << kf.parent;
      if (kf.parent != kNoId) {
        EXPECT_NE(map.keyframe(kf.parent), nullptr) << id;
      }
    }
    ExpectConsistent(map);
  }
  // Nothing moved: each erased keyframe's pose is where it was when erased.
  for (const auto& [id, T] : at_erase) {
    const std::optional<Pose> T_id = map.KeyFramePose(id);
    ASSERT_TRUE(T_id) << id;
    EXPECT_TRUE(T_id->IsApprox(T, 1e-12, 1e-12)) << id;
  }
}

}  // namespace
}  // namespace bimslam::slam
