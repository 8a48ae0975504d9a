// System's input contract and its behaviour without a usable image (fast, synthetic frames;
// tracking rendered and real sequences is in test_system_e2e.cc).
#include "bimslam/slam/system.h"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>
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

// A still camera pitched down 25 deg and rolled 8 deg, as a hand holds it, with a D435i-like
// IMU: 200 Hz, the BMI055's white noise and a turn-on bias of ~50 mg per axis.
struct StillImu {
  Eigen::Matrix3d R_w_c;
  Eigen::Vector3d accel_bias = Eigen::Vector3d(0.45, -0.3, 0.5);     // m/s^2
  Eigen::Vector3d gyro_bias = Eigen::Vector3d(0.01, -0.015, 0.005);  // rad/s (~0.6-0.9 deg/s)
  double accel_sigma = 1.47e-3 * std::sqrt(200.0);                   // per sample
  double gyro_sigma = 2.44e-4 * std::sqrt(200.0);
  std::mt19937_64 rng{9};
  std::int64_t next_ns = 0;

  StillImu() {
    Eigen::Matrix3d upright;  // camera z ahead along world x, camera y down
    upright << 0, 0, 1, -1, 0, 0, 0, -1, 0;
    R_w_c = upright * Eigen::AngleAxisd(-25.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix() *
            Eigen::AngleAxisd(8.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  }
  Eigen::Vector3d up_c() const { return R_w_c.transpose() * Eigen::Vector3d::UnitZ(); }
  // The samples up to t_ns (inclusive) not yet handed out.
  std::vector<ImuSample> Until(std::int64_t t_ns) {
    std::normal_distribution<double> n;
    std::vector<ImuSample> out;
    for (; next_ns <= t_ns; next_ns += 5'000'000) {
      ImuSample s;
      s.t_ns = next_ns;
      s.accel = 9.80665 * up_c() + accel_bias + accel_sigma * Eigen::Vector3d(n(rng), n(rng), n(rng));
      s.gyro = gyro_bias + gyro_sigma * Eigen::Vector3d(n(rng), n(rng), n(rng));
      out.push_back(s);
    }
    return out;
  }
};

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// Up from the accelerometer: the frames of the first second wait (not initialised, not a
// failure), then the map starts with the mean specific force as up. The mean of n = 201
// samples is g up + b + noise of sigma / sqrt(n) per axis, so up is found within |b| / g
// (the bias cannot be told from a tilt) plus four times the noise's share; the gyro's bias
// turns the older samples by at most |b_gyro| x 1 s on top.
TEST(System, StillCameraTakesUpFromTheAccelerometer) {
  StillImu imu;
  SystemOptions options;  // gravity.accelerometer_window_s = 1
  System system(options, kCamera);
  const std::int64_t frame_ns = 33'333'333;  // 30 Hz
  std::optional<FrameReport> first;
  int waited = 0;
  for (int i = 0; i < 40 && !first; ++i) {
    RgbdFrame f = TexturedFrame(i * frame_ns);
    f.imu = imu.Until(f.t_ns);
    const FrameReport r = system.Track(f);
    if (r.status == TrackStatus::kNotInitialised) {
      ++waited;
      EXPECT_LT(f.t_ns, 1'000'000'000) << i;  // only while the window is not covered
    } else {
      EXPECT_EQ(r.status, TrackStatus::kInitialised) << i;
      EXPECT_GE(f.t_ns, 1'000'000'000) << i;
      first = r;
    }
  }
  ASSERT_TRUE(first);
  EXPECT_EQ(waited, 31);  // the frames to 1.000 s, whose samples reach 995 ms
  const Eigen::Vector3d up_estimate = first->T_w_c.rotation().transpose() * Eigen::Vector3d::UnitZ();
  const double g = 9.80665;
  const double tolerance =
      imu.accel_bias.norm() / g + 4.0 * imu.accel_sigma / std::sqrt(201.0) / g + imu.gyro_bias.norm() * 1.0;
  EXPECT_LT(AngleBetween(up_estimate, imu.up_c()), tolerance);
  // And the bias is what is left: with it added the direction agrees far better.
  EXPECT_LT(AngleBetween(up_estimate, g * imu.up_c() + imu.accel_bias), 0.5 * imu.gyro_bias.norm() + 0.002);
  const Result result = system.Finish();
  EXPECT_EQ(result.gravity, UpSource::kAccelerometer);
  EXPECT_EQ(result.frames.size(), 32u);
  EXPECT_EQ(result.maps, 1);
}

// The floor 1.5 m below a camera with the attitude R_w_c, textured with random blocks of grey
// (the blocks fixed on the floor's image, as in TexturedFrame).
RgbdFrame FloorFrame(std::int64_t t_ns, const Eigen::Matrix3d& R_w_c) {
  RgbdFrame f = TexturedFrame(t_ns);
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const Eigen::Vector3d ray_c((u - 319.5) / 615.0, (v - 239.5) / 615.0, 1.0);
      const double down = -(R_w_c * ray_c).z();  // per unit of depth
      f.depth(u, v) = down > 1e-3 ? static_cast<float>(1.5 / down) : std::numeric_limits<float>::quiet_NaN();
    }
  }
  return f;
}

// With level keyframes the map's start takes its up from the level surfaces in the depth, in
// every mode (without, the orb mode keeps the accelerometer's). The accelerometer's up carries
// its bias (|b| / g, 4.3 deg here); the noise-free floor's is exact but for the depth's float
// rounding, well within a tenth of that.
TEST(System, LevelKeyframesStartFromTheFloor) {
  for (const bool level : {false, true}) {
    StillImu imu;
    SystemOptions options;
    options.gravity.level_keyframes = level;
    System system(options, kCamera);
    std::optional<FrameReport> first;
    for (int i = 0; i < 40 && !first; ++i) {
      RgbdFrame f = FloorFrame(i * 33'333'333, imu.R_w_c);
      f.imu = imu.Until(f.t_ns);
      const FrameReport r = system.Track(f);
      if (r.status != TrackStatus::kNotInitialised) first = r;
    }
    ASSERT_TRUE(first) << level;
    const Eigen::Vector3d up_estimate = first->T_w_c.rotation().transpose() * Eigen::Vector3d::UnitZ();
    const double bias_tilt = imu.accel_bias.norm() / 9.80665;
    const Result result = system.Finish();
    if (level) {
      EXPECT_EQ(result.gravity, UpSource::kAccelerometerAndLevelSurfaces);
      EXPECT_LT(AngleBetween(up_estimate, imu.up_c()), 0.1 * bias_tilt);
    } else {
      EXPECT_EQ(result.gravity, UpSource::kAccelerometer);
      EXPECT_GT(AngleBetween(up_estimate, imu.up_c()), 0.5 * bias_tilt);
    }
  }
}

// Without IMU samples nothing waits: the first frame starts the map, upright (as before the
// accelerometer was read); and an attitude given is taken as it is, IMU or not.
TEST(System, WithoutImuOrWithAGivenAttitudeNothingWaits) {
  {
    System system(SystemOptions{}, kCamera);
    const FrameReport r = system.Track(TexturedFrame(0));
    EXPECT_EQ(r.status, TrackStatus::kInitialised);
    EXPECT_TRUE(r.T_w_c.IsApprox(UprightPose(Eigen::Vector3d(0, -1, 0))));
    EXPECT_EQ(system.Finish().gravity, UpSource::kUpright);
  }
  {
    StillImu imu;
    System system(SystemOptions{}, kCamera);
    const Pose given(Eigen::Quaterniond(imu.R_w_c), Eigen::Vector3d(1, 2, 3));
    system.SetInitialPose(given);
    RgbdFrame f = TexturedFrame(0);
    f.imu = imu.Until(0);
    const FrameReport r = system.Track(f);
    EXPECT_EQ(r.status, TrackStatus::kInitialised);
    EXPECT_TRUE(r.T_w_c.IsApprox(given));
    EXPECT_EQ(system.Finish().gravity, UpSource::kGiven);
  }
  {
    // The accelerometer switched off: the IMU's samples only reach the tracker's gyro.
    StillImu imu;
    SystemOptions options;
    options.gravity.from_accelerometer = false;
    System system(options, kCamera);
    RgbdFrame f = TexturedFrame(0);
    f.imu = imu.Until(0);
    EXPECT_EQ(system.Track(f).status, TrackStatus::kInitialised);
    EXPECT_EQ(system.Finish().gravity, UpSource::kUpright);
  }
}

// An IMU that falls silent before the window is covered does not hold the map back: the
// frames after it start the map with what the accelerometer gave.
TEST(System, ASilentImuDoesNotHoldTheMapBack) {
  StillImu imu;
  System system(SystemOptions{}, kCamera);
  const std::int64_t frame_ns = 33'333'333;
  int initialised_at = -1;
  for (int i = 0; i < 20 && initialised_at < 0; ++i) {
    RgbdFrame f = TexturedFrame(i * frame_ns);
    if (i < 5) f.imu = imu.Until(f.t_ns);  // 0.13 s of samples, then none
    if (IsTracked(system.Track(f).status)) initialised_at = i;
  }
  EXPECT_GT(initialised_at, 4);
  EXPECT_LT(initialised_at, 10);  // within a few frames of the silence
  const Result result = system.Finish();
  EXPECT_EQ(result.gravity, UpSource::kAccelerometer);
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
