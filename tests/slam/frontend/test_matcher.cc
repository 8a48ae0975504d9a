// Projection search and descriptor matching on keypoints with known descriptors.
#include "frontend/matcher.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace bimslam::slam {
namespace {

const PinholeIntrinsics kIntrinsics{615.0, 615.0, 319.5, 239.5, 0.075 * 615.0};

Descriptor RandomDescriptor(std::mt19937_64& rng) { return {rng(), rng(), rng(), rng()}; }

// `d` with `bits` distinct bits flipped: Hamming distance exactly `bits`.
Descriptor Flipped(Descriptor d, int bits, std::mt19937_64& rng) {
  std::vector<int> order(256);
  for (int i = 0; i < 256; ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  for (int i = 0; i < bits; ++i) d[order[i] / 64] ^= std::uint64_t{1} << (order[i] % 64);
  return d;
}

struct Scene {
  Pose T_c_w;
  Features features;
  std::vector<ProjectedPoint> points;
  std::vector<int> keypoint_of;  // per point: the keypoint it should match
};

// Points 1-5 m away; each has a keypoint within 1.5 px of its projection (descriptor 0-20 bits
// off) and two distractors 3-6 px away with unrelated descriptors.
Scene MakeScene(int n, std::mt19937_64& rng) {
  Scene s;
  s.T_c_w = Pose::Exp((Pose::Vector6() << 0.1, 0.2, -0.3, 0.05, 0.1, -0.02).finished());
  std::uniform_real_distribution<double> unit(-1.0, 1.0), depth(1.0, 5.0), jitter(-1.5, 1.5), away(3.0, 6.0);
  std::uniform_int_distribution<int> bits(0, 20);
  for (int i = 0; i < n; ++i) {
    const double z = depth(rng);
    const Eigen::Vector3d p_c(0.4 * z * unit(rng), 0.3 * z * unit(rng), z);
    Eigen::Vector2d uv;
    EXPECT_TRUE(ProjectToPixel(p_c, kIntrinsics, &uv)) << "behind";
    ProjectedPoint pp;
    pp.id = 1000 + i;
    pp.p_w = s.T_c_w.Inverse() * p_c;
    pp.descriptor = RandomDescriptor(rng);
    pp.radius = 8.0;
    pp.angle_deg = 30.0;
    s.points.push_back(pp);
    Keypoint k;
    k.uv = k.uv_undistorted = uv + Eigen::Vector2d(jitter(rng), jitter(rng));
    k.depth = z;
    k.u_right = k.uv.x() - kIntrinsics.baseline_fx / z;
    k.angle_deg = 30.0;
    s.keypoint_of.push_back(static_cast<int>(s.features.size()));
    s.features.keypoints.push_back(k);
    s.features.descriptors.push_back(Flipped(pp.descriptor, bits(rng), rng));
    for (int d = 0; d < 2; ++d) {
      Keypoint distractor = k;
      distractor.uv = distractor.uv_undistorted = uv + Eigen::Vector2d(away(rng), d ? away(rng) : -away(rng));
      distractor.u_right = distractor.uv.x() - kIntrinsics.baseline_fx / z;
      s.features.keypoints.push_back(distractor);
      s.features.descriptors.push_back(RandomDescriptor(rng));
    }
  }
  s.features.grid = FeatureGrid(s.features.keypoints, 0.0, 640.0, 0.0, 480.0);
  return s;
}

TEST(SearchByProjection, FindsEachPointsOwnKeypoint) {
  std::mt19937_64 rng(41);
  const Scene s = MakeScene(150, rng);
  std::vector<PointId> matches(s.features.size(), kNoId);
  ProjectionSearch search;
  search.check_orientation = true;
  const int n = SearchByProjection(s.features, s.T_c_w, kIntrinsics, s.points, search, &matches);
  // Two points may project within a few pixels of each other and share a window; still each
  // finds its own keypoint, as the others' descriptors are ~128 bits away.
  EXPECT_EQ(n, 150);
  for (size_t i = 0; i < s.points.size(); ++i) EXPECT_EQ(matches[s.keypoint_of[i]], s.points[i].id) << i;
  // A second search adds nothing: every keypoint it would take is taken.
  EXPECT_EQ(SearchByProjection(s.features, s.T_c_w, kIntrinsics, s.points, search, &matches), 0);
}

TEST(SearchByProjection, RespectsDistanceDepthWindowAndOneToOne) {
  std::mt19937_64 rng(42);
  Scene s = MakeScene(4, rng);
  // Point 0: its descriptor is now far from every keypoint's.
  s.points[0].descriptor = Flipped(s.features.descriptors[s.keypoint_of[0]], 120, rng);
  // Point 1: its keypoint's depth disagrees with the projection (u_r 30 px off).
  s.features.keypoints[s.keypoint_of[1]].u_right -= 30.0;
  // Point 2: a window smaller than the keypoint's offset from the projection.
  s.points[2].radius = 0.0;
  s.features.keypoints[s.keypoint_of[2]].uv_undistorted += Eigen::Vector2d(2.0, 0.0);
  // Point 3 twice: the copy with the closer descriptor keeps the keypoint.
  s.points[3].descriptor = Flipped(s.features.descriptors[s.keypoint_of[3]], 5, rng);
  ProjectedPoint twin = s.points[3];
  twin.id = 77;
  twin.descriptor = s.features.descriptors[s.keypoint_of[3]];  // distance 0
  s.points.push_back(twin);
  s.features.grid = FeatureGrid(s.features.keypoints, 0.0, 640.0, 0.0, 480.0);
  std::vector<PointId> matches(s.features.size(), kNoId);
  const int n = SearchByProjection(s.features, s.T_c_w, kIntrinsics, s.points, ProjectionSearch{}, &matches);
  EXPECT_EQ(n, 1);
  EXPECT_EQ(matches[s.keypoint_of[0]], kNoId);
  EXPECT_EQ(matches[s.keypoint_of[1]], kNoId);
  EXPECT_EQ(matches[s.keypoint_of[2]], kNoId);
  EXPECT_EQ(matches[s.keypoint_of[3]], 77);
  // Without the depth check point 1 is found.
  std::fill(matches.begin(), matches.end(), kNoId);
  ProjectionSearch no_depth;
  no_depth.check_depth = false;
  SearchByProjection(s.features, s.T_c_w, kIntrinsics, s.points, no_depth, &matches);
  EXPECT_EQ(matches[s.keypoint_of[1]], s.points[1].id);
}

TEST(MatchByDescriptor, KeepsClearMatchesAndRejectsAmbiguousOnes) {
  std::mt19937_64 rng(43);
  Features from, to;
  std::vector<PointId> from_points;
  auto add = [](Features& f, const Descriptor& d) {
    Keypoint k;
    k.angle_deg = 10.0;
    f.keypoints.push_back(k);
    f.descriptors.push_back(d);
    return static_cast<int>(f.size()) - 1;
  };
  std::vector<int> clear, ambiguous, far;
  for (int i = 0; i < 40; ++i) {
    const Descriptor base = RandomDescriptor(rng);
    add(from, base);
    from_points.push_back(500 + i);
    if (i % 3 == 0) {
      clear.push_back(add(to, Flipped(base, 12, rng)));  // alone: 12 bits, the rest ~128
    } else if (i % 3 == 1) {
      // Two candidates at 20 and 22 bits: 20 > 0.7 * 22, rejected by the ratio test.
      const Descriptor a = Flipped(base, 20, rng);
      ambiguous.push_back(add(to, a));
      add(to, Flipped(base, 22, rng));
    } else {
      far.push_back(add(to, Flipped(base, 60, rng)));  // above kDescriptorLow
    }
  }
  add(from, RandomDescriptor(rng));
  from_points.push_back(kNoId);  // a keypoint without a point is never matched
  int matched = -1;
  const std::vector<PointId> out = MatchByDescriptor(from, from_points, to, 0.7, &matched);
  ASSERT_EQ(out.size(), to.size());
  EXPECT_EQ(matched, static_cast<int>(clear.size()));
  for (size_t c = 0; c < clear.size(); ++c) EXPECT_EQ(out[clear[c]], 500 + 3 * static_cast<PointId>(c));
  for (int j : ambiguous) EXPECT_EQ(out[j], kNoId);
  for (int j : far) EXPECT_EQ(out[j], kNoId);
  // With the ratio test off (1.0) the ambiguous ones match their nearer candidate.
  const std::vector<PointId> loose = MatchByDescriptor(from, from_points, to, 1.0, &matched);
  for (size_t a = 0; a < ambiguous.size(); ++a) EXPECT_EQ(loose[ambiguous[a]], 501 + 3 * static_cast<PointId>(a));
}

}  // namespace
}  // namespace bimslam::slam
