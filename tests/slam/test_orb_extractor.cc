// The ORB extractor on a synthetic textured image with known depth: count, spread, octaves,
// depth and virtual right coordinate, no depth where it is invalid or jumps, determinism.
#include "bimslam/slam/orb_extractor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace bimslam::slam {
namespace {

const CameraModel kCamera = CameraModel::Pinhole(640, 480, 615.0, 615.0, 319.5, 239.5);
constexpr double kBaselineFx = 0.075 * 615.0;

// Depth regions of the test frame (u ranges): a slanted plane, invalid depth, then a step.
constexpr int kNanBegin = 400, kNanEnd = 480;           // NaN in [400, 480)
constexpr int kStep = 560;                              // 2.5 m left of it, 4.5 m right of it (u >= 480)
double SlantedDepth(int u) { return 1.5 + 0.002 * u; }  // 2 mm per pixel: smooth

// Blocks of random grey at three sizes: corners at every pyramid level.
RgbdFrame TexturedFrame(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  RgbdFrame frame;
  frame.t_ns = 1;
  frame.colour = Image<Rgb8>(640, 480);
  frame.depth = Image<float>(640, 480);
  std::vector<int> grey(640 * 480, 0);
  for (int block : {5, 17, 43}) {
    std::uniform_int_distribution<int> level(0, 85);
    const int cols = 640 / block + 1, rows = 480 / block + 1;
    std::vector<int> values(cols * rows);
    for (int& v : values) v = level(rng);
    for (int v = 0; v < 480; ++v) {
      for (int u = 0; u < 640; ++u) grey[v * 640 + u] += values[(v / block) * cols + u / block];
    }
  }
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const auto g = static_cast<std::uint8_t>(grey[v * 640 + u]);
      frame.colour(u, v) = Rgb8{g, g, g};
      float z;
      if (u < kNanBegin) {
        z = static_cast<float>(SlantedDepth(u));
      } else if (u < kNanEnd) {
        z = std::numeric_limits<float>::quiet_NaN();
      } else {
        z = u < kStep ? 2.5f : 4.5f;
      }
      frame.depth(u, v) = z;
    }
  }
  return frame;
}

TEST(OrbExtractor, KeypointsAreBoundedSpreadAndOnThePyramid) {
  const ExtractorOptions options;
  const OrbExtractor extractor(options, kCamera);
  const Features f = extractor.Extract(TexturedFrame(1), kBaselineFx, 10.0);
  ASSERT_GT(f.size(), 0.8 * options.features);  // a texture this rich fills the budget
  EXPECT_LE(static_cast<int>(f.size()), options.features);
  EXPECT_EQ(f.descriptors.size(), f.size());
  int quadrant[4] = {0, 0, 0, 0};
  std::vector<int> per_level(options.levels, 0);
  for (const Keypoint& k : f.keypoints) {
    ASSERT_GE(k.octave, 0);
    ASSERT_LT(k.octave, options.levels);
    ++per_level[k.octave];
    EXPECT_GE(k.uv.x(), 0.0);
    EXPECT_LT(k.uv.x(), 640.0);
    EXPECT_GE(k.uv.y(), 0.0);
    EXPECT_LT(k.uv.y(), 480.0);
    EXPECT_EQ(k.uv, k.uv_undistorted);  // no distortion
    EXPECT_GE(k.angle_deg, 0.0);
    EXPECT_LT(k.angle_deg, 360.0);
    ++quadrant[(k.uv.x() >= 320.0 ? 1 : 0) + (k.uv.y() >= 240.0 ? 2 : 0)];
  }
  // Uniform texture: each quadrant holds about a quarter; far less means they are piled up.
  for (int q = 0; q < 4; ++q) EXPECT_GT(quadrant[q], 0.15 * f.size()) << "quadrant " << q;
  // Every level contributes, the finest the most (ORB-SLAM's geometric split).
  for (int l = 0; l < options.levels; ++l) EXPECT_GT(per_level[l], 0) << "level " << l;
  EXPECT_GT(per_level[0], per_level[options.levels - 1]);
}

TEST(OrbExtractor, DepthAndVirtualRightWhereDepthIsValidAndSmooth) {
  const OrbExtractor extractor(ExtractorOptions{}, kCamera);
  const Features f = extractor.Extract(TexturedFrame(2), kBaselineFx, 10.0);
  int smooth = 0, invalid = 0, at_step = 0;
  for (const Keypoint& k : f.keypoints) {
    const int u = static_cast<int>(std::lround(k.uv.x()));
    // The depth looked up is the rounded pixel's, checked against its 5x5 neighbourhood:
    // pixels u in [kStep - 2, kStep + 1] have both sides of the step within 2 pixels.
    if (u <= kNanBegin - 3) {
      ++smooth;
      ASSERT_TRUE(k.has_depth()) << k.uv.transpose();
      EXPECT_FLOAT_EQ(k.depth, static_cast<float>(SlantedDepth(u)));
      // Left of u = b f / z the virtual right u would be negative: it is clamped to 0, which
      // still counts as depth.
      EXPECT_NEAR(k.u_right, std::max(0.0, k.uv_undistorted.x() - kBaselineFx / k.depth), 1e-9);
    } else if (u >= kNanBegin && u < kNanEnd) {
      ++invalid;
      EXPECT_FALSE(k.has_depth()) << k.uv.transpose();
      EXPECT_LT(k.u_right, 0.0);
      EXPECT_TRUE(std::isnan(k.depth));
    } else if (u >= kStep - 2 && u <= kStep + 1) {
      ++at_step;
      EXPECT_FALSE(k.has_depth()) << "on the depth step: " << k.uv.transpose();
    } else if (u >= kNanEnd + 3 && (u < kStep - 2 || u > kStep + 1)) {
      EXPECT_TRUE(k.has_depth()) << k.uv.transpose();
      EXPECT_FLOAT_EQ(k.depth, u < kStep ? 2.5f : 4.5f);
    }
  }
  EXPECT_GT(smooth, 200);
  EXPECT_GT(invalid, 20);
  EXPECT_GT(at_step, 0);
  // Beyond max_depth_m the depth is ignored.
  const Features near = extractor.Extract(TexturedFrame(2), kBaselineFx, 3.0);
  for (const Keypoint& k : near.keypoints) {
    if (k.has_depth()) {
      EXPECT_LE(k.depth, 3.0);
    }
    if (std::lround(k.uv.x()) >= kStep + 3) {
      EXPECT_FALSE(k.has_depth());
    }
  }
}

TEST(OrbExtractor, IdenticalInputGivesIdenticalFeatures) {
  const OrbExtractor a(ExtractorOptions{}, kCamera), b(ExtractorOptions{}, kCamera);
  const RgbdFrame frame = TexturedFrame(3);
  const Features f1 = a.Extract(frame, kBaselineFx, 10.0), f2 = a.Extract(frame, kBaselineFx, 10.0);
  const Features f3 = b.Extract(frame, kBaselineFx, 10.0);
  ASSERT_EQ(f1.size(), f2.size());
  ASSERT_EQ(f1.size(), f3.size());
  for (size_t i = 0; i < f1.size(); ++i) {
    EXPECT_EQ(f1.descriptors[i], f2.descriptors[i]);
    EXPECT_EQ(f1.descriptors[i], f3.descriptors[i]);
    EXPECT_EQ(f1.keypoints[i].uv, f3.keypoints[i].uv);
    EXPECT_EQ(f1.keypoints[i].octave, f3.keypoints[i].octave);
    EXPECT_EQ(f1.keypoints[i].angle_deg, f3.keypoints[i].angle_deg);
  }
}

TEST(OrbExtractor, ABlackImageHasNoKeypointsAndBadOptionsThrow) {
  const OrbExtractor extractor(ExtractorOptions{}, kCamera);
  RgbdFrame black;
  black.colour = Image<Rgb8>(640, 480);
  black.depth = Image<float>(640, 480, std::numeric_limits<float>::quiet_NaN());
  EXPECT_EQ(extractor.Extract(black, kBaselineFx, 10.0).size(), 0u);
  ExtractorOptions bad;
  bad.levels = 0;
  EXPECT_THROW(OrbExtractor(bad, kCamera), std::invalid_argument);
  CameraModel bad_camera = kCamera;
  bad_camera.fx = -1.0;
  EXPECT_THROW(OrbExtractor(ExtractorOptions{}, bad_camera), std::invalid_argument);
}

TEST(FeatureGrid, FindsExactlyTheKeypointsInTheWindow) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0.0, 640.0), v(0.0, 480.0);
  std::vector<Keypoint> keypoints(500);
  for (size_t i = 0; i < keypoints.size(); ++i) {
    keypoints[i].uv_undistorted = Eigen::Vector2d(u(rng), v(rng));
    keypoints[i].octave = static_cast<int>(i % 8);
  }
  const FeatureGrid grid(keypoints, 0.0, 640.0, 0.0, 480.0);
  for (int trial = 0; trial < 50; ++trial) {
    const double cu = u(rng), cv = v(rng), r = 5.0 + trial;
    const int min_level = trial % 3, max_level = trial % 2 ? -1 : 5;
    std::vector<int> expected;
    for (int i = 0; i < static_cast<int>(keypoints.size()); ++i) {
      const Keypoint& k = keypoints[i];
      if (k.octave < min_level || (max_level >= 0 && k.octave > max_level)) continue;
      if (std::abs(k.uv_undistorted.x() - cu) <= r && std::abs(k.uv_undistorted.y() - cv) <= r) expected.push_back(i);
    }
    EXPECT_EQ(grid.InArea(keypoints, cu, cv, r, min_level, max_level), expected) << trial;
  }
}

}  // namespace
}  // namespace bimslam::slam
