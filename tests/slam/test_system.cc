// System's input contract and its behaviour without a usable image (fast, synthetic frames;
// tracking rendered and real sequences is in test_system_e2e.cc).
#include "bimslam/slam/system.h"

#include <gtest/gtest.h>

#include <random>

namespace bimslam::slam {
namespace {

const CameraModel kCamera = CameraModel::Pinhole(640, 480, 615.0, 615.0, 319.5, 239.5);

// Random blocks of grey on a wall 2 m away: plenty of keypoints with depth.
RgbdFrame TexturedFrame(std::int64_t t_ns) {
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<int> grey(0, 255);
  RgbdFrame f;
  f.t_ns = t_ns;
  f.colour = Image<Rgb8>(640, 480);
  f.depth = Image<float>(640, 480, 2.0f);
  std::vector<std::uint8_t> blocks(80 * 60);
  for (auto& b : blocks) b = static_cast<std::uint8_t>(grey(rng));
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const std::uint8_t g = blocks[(v / 8) * 80 + u / 8];
      f.colour(u, v) = Rgb8{g, g, g};
    }
  }
  return f;
}

RgbdFrame BlackFrame(std::int64_t t_ns) {
  RgbdFrame f;
  f.t_ns = t_ns;
  f.colour = Image<Rgb8>(640, 480);
  f.depth = Image<float>(640, 480, std::numeric_limits<float>::quiet_NaN());
  return f;
}

TEST(System, RejectsOutOfOrderFramesAndWrongSizes) {
  System system(SystemOptions{}, kCamera);
  EXPECT_EQ(system.Track(TexturedFrame(1000)).status, TrackStatus::kInitialised);
  EXPECT_THROW(system.Track(TexturedFrame(1000)), std::invalid_argument);  // same time
  EXPECT_THROW(system.Track(TexturedFrame(999)), std::invalid_argument);   // earlier
  RgbdFrame small;
  small.t_ns = 2000;
  small.colour = Image<Rgb8>(320, 240);
  small.depth = Image<float>(320, 240, 2.0f);
  EXPECT_THROW(system.Track(small), std::invalid_argument);
  RgbdFrame mismatched = TexturedFrame(3000);
  mismatched.depth = Image<float>(320, 240, 2.0f);
  EXPECT_THROW(system.Track(mismatched), std::invalid_argument);
  // The rejected frames changed nothing: the next good one is tracked.
  EXPECT_EQ(system.Track(TexturedFrame(4000)).status, TrackStatus::kTracked);
  const Result result = system.Finish();
  ASSERT_EQ(result.frames.size(), 2u);
  // Standing still: the second frame where the first is (the map starts upright there).
  EXPECT_TRUE(result.frames[1].T_w_c.IsApprox(result.frames[0].T_w_c, 1e-3, 1e-3));
}

TEST(System, RejectsInvalidOptionsAndCamera) {
  SystemOptions bad;
  bad.tracker.min_inliers = 0;
  EXPECT_THROW(System(bad, kCamera), std::invalid_argument);
  CameraModel camera = kCamera;
  camera.width = 0;
  EXPECT_THROW(System(SystemOptions{}, camera), std::invalid_argument);
}

TEST(System, BlackFramesAreNotInitialisedNotACrash) {
  for (bool threaded : {false, true}) {
    SystemOptions options;
    options.threaded = threaded;
    System system(options, kCamera);
    for (int i = 0; i < 10; ++i) {
      const FrameReport r = system.Track(BlackFrame(i * 33'000'000));
      EXPECT_EQ(r.status, TrackStatus::kNotInitialised) << i;
      EXPECT_EQ(r.keypoints, 0);
      EXPECT_FALSE(IsTracked(r.status));
    }
    const Result result = system.Finish();
    EXPECT_EQ(result.frames.size(), 10u);
    EXPECT_EQ(result.maps, 0);
    EXPECT_TRUE(result.keyframes.empty());
    EXPECT_TRUE(result.map_points_w.empty());
    // A map starts with the first usable frame.
    System late(options, kCamera);
    late.SetInitialPose(Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 2, 3)));
    EXPECT_EQ(late.Track(BlackFrame(0)).status, TrackStatus::kNotInitialised);
    const FrameReport first = late.Track(TexturedFrame(33'000'000));
    EXPECT_EQ(first.status, TrackStatus::kInitialised);
    EXPECT_TRUE(first.T_w_c.IsApprox(Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 2, 3))));
    EXPECT_EQ(late.Finish().maps, 1);
  }
}

TEST(System, StatusNames) {
  EXPECT_STREQ(ToString(TrackStatus::kLost), "lost");
  EXPECT_STREQ(ToString(TrackStatus::kNewMap), "new_map");
  EXPECT_TRUE(IsTracked(TrackStatus::kRelocalised));
  EXPECT_FALSE(IsTracked(TrackStatus::kLost));
  EXPECT_FALSE(IsTracked(TrackStatus::kNotInitialised));
}

}  // namespace
}  // namespace bimslam::slam
