// The walk, view and texture statistics on cases whose answers follow from the geometry: a
// turn at a known rate, a view filled by one plane at a known distance, a view half filled,
// texture on a wall and on a floor.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "bimslam/bench/runner.h"
#include "bimslam/bench/scenario.h"
#include "bimslam/bench/walk_stats.h"
#include "bimslam/core/random.h"

namespace bimslam::bench {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(Distribution, QuantilesInterpolateLinearlyAndSkipNonFiniteValues) {
  std::vector<double> v;
  for (int i = 1; i <= 11; ++i) v.push_back(i);
  v.push_back(std::numeric_limits<double>::quiet_NaN());
  const Distribution d = Distribution::Of(v);
  EXPECT_EQ(d.n, 11u);
  EXPECT_DOUBLE_EQ(d.mean, 6.0);
  EXPECT_DOUBLE_EQ(d.p10, 2.0);
  EXPECT_DOUBLE_EQ(d.median, 6.0);
  EXPECT_DOUBLE_EQ(d.p90, 10.0);
  EXPECT_DOUBLE_EQ(Distribution::Of({1.0, 2.0}).median, 1.5);
  EXPECT_EQ(Distribution::Of({}).n, 0u);
}

TEST(MotionRates, AConstantTurnWhileWalkingGivesItsRateAndSpeedInEveryWindow) {
  // 100 Hz, 20 s: yaw at 30 deg/s about z, walking at 0.5 m/s along x.
  StampedTrajectory poses;
  const double rate = 30.0 * kPi / 180.0;
  for (int k = 0; k <= 2000; ++k) {
    const double t = k * 0.01;
    const Eigen::Quaterniond q(Eigen::AngleAxisd(rate * t, Eigen::Vector3d::UnitZ()));
    poses.push_back({static_cast<std::int64_t>(k) * 10'000'000, Pose(q, Eigen::Vector3d(0.5 * t, 0, 0))});
  }
  std::vector<double> rates, speeds;
  MotionRates(poses, 0.1, &rates, &speeds);
  ASSERT_EQ(rates.size(), 200u);  // 20 s in windows of 0.1 s
  for (double r : rates) EXPECT_NEAR(r, 30.0, 1e-6);
  for (double s : speeds) EXPECT_NEAR(s, 0.5, 1e-9);
}

TEST(MotionRates, AGapInTheRecordingIsNotAWindow) {
  StampedTrajectory poses;
  poses.push_back({0, Pose()});
  poses.push_back({100'000'000, Pose()});
  // 5 s without motion capture, then a jump: no window spans it.
  poses.push_back({5'100'000'000, Pose(Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ())),
                                       Eigen::Vector3d(3, 0, 0))});
  std::vector<double> rates, speeds;
  MotionRates(poses, 0.1, &rates, &speeds);
  ASSERT_EQ(rates.size(), 1u);
  EXPECT_DOUBLE_EQ(rates[0], 0.0);
}

// A 320x240 camera looking along +z (level: up is -y in the camera frame).
CameraModel Camera() { return CameraModel::Pinhole(320, 240, 300.0, 300.0, 159.5, 119.5); }

RgbdFrame TexturedFrame(std::uint64_t seed) {
  RgbdFrame f;
  f.colour = Image<Rgb8>(320, 240);
  f.depth = Image<float>(320, 240, std::numeric_limits<float>::quiet_NaN());
  // Blocks of random grey: corners everywhere.
  Rng rng(seed);
  for (int by = 0; by < 240; by += 8) {
    for (int bx = 0; bx < 320; bx += 8) {
      const auto g = static_cast<std::uint8_t>(UniformReal(rng, 0.0, 255.0));
      for (int v = by; v < by + 8; ++v) {
        for (int u = bx; u < bx + 8; ++u) f.colour(u, v) = Rgb8{g, g, g};
      }
    }
  }
  return f;
}

TEST(ViewMeter, AWallFillingTheViewIsOnePlaneAtItsDistanceWithEveryKeypointOnIt) {
  RgbdFrame f = TexturedFrame(1);
  for (int v = 0; v < 240; ++v) {
    for (int u = 0; u < 320; ++u) f.depth(u, v) = 1.5f;
  }
  const ViewMeter meter(Camera(), WalkStatsOptions{}, slam::ExtractorOptions{});
  const ViewStats s = meter.Measure(f, Eigen::Vector3d(0, -1, 0));
  ASSERT_TRUE(s.facing_distance_m.has_value());
  EXPECT_FLOAT_EQ(*s.facing_distance_m, 1.5f);
  // RgbdPlane grows the plane over whole blocks: all but a part block at the border.
  EXPECT_GT(s.largest_plane_share, 0.9);
  EXPECT_GT(s.keypoints, 100u);
  ASSERT_TRUE(s.vertical_keypoint_share.has_value());
  EXPECT_GT(*s.vertical_keypoint_share, 0.9);
}

TEST(ViewMeter, AFloorIsNotVerticalAndPartOfAViewIsThatPart) {
  // A camera pitched 45 degrees down, 1.5 m above a floor: every ray meets it, between 1.5 m
  // and 3.6 m away. Only the rows below 140 have depth (100 of 240 rows).
  RgbdFrame f = TexturedFrame(2);
  const CameraModel c = Camera();
  const double pitch = kPi / 4.0;
  for (int v = 140; v < 240; ++v) {
    const double dy = (v - c.cy) / c.fy;
    for (int u = 0; u < 320; ++u) f.depth(u, v) = static_cast<float>(1.5 / (dy * std::cos(pitch) + std::sin(pitch)));
  }
  const Eigen::Vector3d up_c(0.0, -std::cos(pitch), -std::sin(pitch));
  const ViewMeter meter(c, WalkStatsOptions{}, slam::ExtractorOptions{});
  const ViewStats s = meter.Measure(f, up_c);
  EXPECT_FALSE(s.facing_distance_m.has_value());  // the central patch is mostly without depth
  // The floor covers 100/240 of the view; RgbdPlane keeps whole blocks, a little less.
  EXPECT_GT(s.largest_plane_share, 0.3);
  EXPECT_LE(s.largest_plane_share, 100.0 / 240.0 + 1e-9);
  ASSERT_TRUE(s.vertical_keypoint_share.has_value());
  EXPECT_LT(*s.vertical_keypoint_share, 0.05);
  // Without up, nothing can be called vertical.
  EXPECT_FALSE(meter.Measure(f, std::nullopt).vertical_keypoint_share.has_value());
}

TEST(WalkStatsCollector, CountsTheFramesFilledByOnePlane) {
  WalkStatsCollector c("x");
  ViewStats filled, open;
  filled.largest_plane_share = 0.95;
  open.largest_plane_share = 0.4;
  c.AddView(filled);
  c.AddView(open);
  c.AddView(open);
  c.AddView(open);
  const WalkStats s = c.Finish();
  EXPECT_EQ(s.frames, 4u);
  EXPECT_DOUBLE_EQ(s.filled_frame_share, 0.25);
  EXPECT_NE(WalkStatsMarkdown({s}).find("25.0 %"), std::string::npos);
}

// A paper walk against the real handheld references (bench/RESULTS.md, walk statistics), every
// 30th frame at the runs' 424x240 / 15 Hz. Real recordings (TUM fr2/desk, fr1/xyz, ICL-NUIM
// kt3): angular rate medians 6.0-11.3 deg/s over 0.5 s; no frame with one plane over 80 % of
// the view. A walk through rooms and back turns more than a desk sequence; the bounds allow for
// that, and for the 85 frames measured (one frame is 1.2 %).
WalkStats Office14(const std::vector<std::string>& extra = {}) {
  std::vector<std::string> overrides = {"sensor.base=d435i-424", "sensor.depth.rate_hz=15"};
  overrides.insert(overrides.end(), extra.begin(), extra.end());
  const Scenario s = LoadScenario("scenarios/paper/office1-4.yaml", overrides);
  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(2);
  return MeasureScenarioWalk(s, 30, device, pool);
}

TEST(WalkStats, APaperWalkTurnsAndFacesWallsAsHandheldRecordingsDo) {
  const WalkStats walk = Office14();
  EXPECT_GE(walk.angular_rate_deg_s.median, 5.0);
  EXPECT_LE(walk.angular_rate_deg_s.median, 13.0);
  EXPECT_GE(walk.angular_rate_deg_s.p10, 2.0);  // a hand is never quite still
  // Turns as slow as a person filming turns: the real references' p90 is 15.5-18.6 deg/s
  // (bench/RESULTS.md). The walk turns at a steady peak_turn_rate once under way (0.3 rad/s,
  // 17.2 deg/s), and the hand's wander (0.08 rad/s RMS, 4.6 deg/s) adds to it: the p90 of the
  // sum is under the rate plus 1.5 sigma of the wander (0.5 rad/s with a single-peaked turn
  // profile gave 27, turning back on the spot at 0.8 rad/s 43).
  const double rate_deg_s = 0.3 * 180.0 / M_PI, wander_deg_s = 0.08 * 180.0 / M_PI;
  EXPECT_LT(walk.angular_rate_deg_s.p90, rate_deg_s + 1.5 * wander_deg_s);
  EXPECT_LT(walk.filled_frame_share, 0.05);
  EXPECT_LT(walk.largest_plane_share.median, 0.45);
  // Without the gaze seek the camera stares at the walls it walks towards; the stress option
  // that inspects walls close up stares more.
  const WalkStats no_seek = Office14({"trajectory.walk.gaze_seek=0"});
  EXPECT_GT(no_seek.filled_frame_share, walk.filled_frame_share + 0.03);
  const WalkStats inspecting = Office14({"trajectory.walk.inspect_walls_m=1.2"});
  EXPECT_GT(inspecting.filled_frame_share, walk.filled_frame_share + 0.03);
  // The stress option of fast turns turns faster.
  const WalkStats fast = Office14({"trajectory.walk.peak_turn_rate=1.2"});
  EXPECT_GT(fast.angular_rate_deg_s.p90, walk.angular_rate_deg_s.p90 + 10.0);
  // Without the wander a standing camera is still: the slowest tenth of the windows stops.
  const WalkStats steady = Office14({"trajectory.walk.gaze_wander_rate=0"});
  EXPECT_LT(steady.angular_rate_deg_s.p10, 1.0);
}

}  // namespace
}  // namespace bimslam::bench
