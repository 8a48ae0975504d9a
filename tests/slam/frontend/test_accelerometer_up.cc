#include "frontend/accelerometer_up.h"

#include <gtest/gtest.h>

#include <cmath>

#include "bimslam/core/random.h"

namespace bimslam::slam {
namespace {

constexpr double kG = 9.80665;
constexpr std::int64_t kStepNs = 5'000'000;  // 200 Hz

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// A camera pitched down 30 deg and rolled 10 deg from upright (y down, z forward).
Eigen::Matrix3d TiltedR_w_c() {
  Eigen::Matrix3d upright;  // camera z ahead along world x, camera y down
  upright << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return upright * Eigen::AngleAxisd(-30.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix() *
         Eigen::AngleAxisd(10.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

TEST(AccelerometerUp, CoversTheWindowAndKeepsOnlyIt) {
  AccelerometerUp up(1.0);
  EXPECT_TRUE(up.empty());
  EXPECT_FALSE(up.UpAt(0));
  std::vector<ImuSample> samples;
  for (int i = 0; i < 200; ++i) samples.push_back({i * kStepNs, Eigen::Vector3d(0, -kG, 0), Eigen::Vector3d::Zero()});
  up.Add(samples);
  EXPECT_FALSE(up.Covered());  // 199 steps: 0.995 s
  up.Add({{200 * kStepNs, Eigen::Vector3d(0, -kG, 0), Eigen::Vector3d::Zero()}});
  EXPECT_TRUE(up.Covered());
  EXPECT_EQ(*up.last_sample_ns(), 200 * kStepNs);
  // Samples not after the newest are ignored.
  up.Add({{100 * kStepNs, Eigen::Vector3d(kG, 0, 0), Eigen::Vector3d::Zero()}});
  EXPECT_LT(AngleBetween(*up.UpAt(200 * kStepNs), Eigen::Vector3d(0, -1, 0)), 1e-12);
  // A second of a camera on its side: the window holds the samples of the last second, its
  // ends included, so one of the upright ones is still in...
  samples.clear();
  for (int i = 201; i <= 400; ++i) samples.push_back({i * kStepNs, Eigen::Vector3d(kG, 0, 0), Eigen::Vector3d::Zero()});
  up.Add(samples);
  EXPECT_NEAR(AngleBetween(*up.UpAt(400 * kStepNs), Eigen::Vector3d(1, 0, 0)), std::atan2(1.0, 200.0), 1e-12);
  // ... and with the next the first second has left it.
  up.Add({{401 * kStepNs, Eigen::Vector3d(kG, 0, 0), Eigen::Vector3d::Zero()}});
  EXPECT_LT(AngleBetween(*up.UpAt(401 * kStepNs), Eigen::Vector3d(1, 0, 0)), 1e-12);
}

// A still, tilted camera with the BMI055's noise and a turn-on bias b: the mean of n samples
// is g up + b + noise of sigma / sqrt(n) per axis, so the direction is within |b| / g of up
// (to first order) plus the noise's share, and within the noise's share of up + b / g.
TEST(AccelerometerUp, StillCameraReadsUpToItsBias) {
  const Eigen::Matrix3d R_w_c = TiltedR_w_c();
  const Eigen::Vector3d up_c = R_w_c.transpose() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d bias(0.3, -0.2, 0.5);  // m/s^2, ~70 mg per axis
  const double sigma = 1.47e-3 * std::sqrt(200.0);
  Rng rng(3);
  std::vector<ImuSample> samples;
  for (int i = 0; i <= 200; ++i) {
    ImuSample s;
    s.t_ns = i * kStepNs;
    s.accel = kG * up_c + bias + sigma * Eigen::Vector3d(StandardNormal(rng), StandardNormal(rng), StandardNormal(rng));
    samples.push_back(s);
  }
  AccelerometerUp up(1.0);
  up.Add(samples);
  ASSERT_TRUE(up.Covered());
  const Eigen::Vector3d estimate = *up.UpAt(200 * kStepNs);
  const double noise = 4.0 * sigma / std::sqrt(201.0) / kG;
  EXPECT_LT(AngleBetween(estimate, up_c), bias.norm() / kG + noise);
  EXPECT_LT(AngleBetween(estimate, kG * up_c + bias), noise);
  EXPECT_GT(AngleBetween(estimate, up_c), 0.01);  // the bias is not removed: nothing could
}

// A camera turning about an axis off gravity: each sample is turned into the axes of the time
// asked, so the up found is that time's, not the window's average attitude.
TEST(AccelerometerUp, TurnsEverySampleIntoTheCurrentAxes) {
  const Eigen::Vector3d w_c(0.4, 0.9, -0.3);  // rad/s, in the camera's axes
  const Eigen::Matrix3d R_w_c0 = TiltedR_w_c();
  const auto R_w_c = [&](std::int64_t t_ns) -> Eigen::Matrix3d {
    return R_w_c0 * Eigen::AngleAxisd(w_c.norm() * t_ns * 1e-9, w_c.normalized()).toRotationMatrix();
  };
  std::vector<ImuSample> samples;
  for (int i = 0; i <= 200; ++i) {
    ImuSample s;
    s.t_ns = i * kStepNs;
    s.accel = R_w_c(s.t_ns).transpose() * Eigen::Vector3d(0, 0, kG);
    s.gyro = w_c;
    samples.push_back(s);
  }
  AccelerometerUp up(1.0);
  up.Add(samples);
  const std::int64_t t = 200 * kStepNs + 20'000'000;  // a frame 20 ms after the last sample
  const Eigen::Vector3d truth = R_w_c(t).transpose() * Eigen::Vector3d::UnitZ();
  EXPECT_LT(AngleBetween(*up.UpAt(t), truth), 1e-9);
  // Without the turn the mean would be ~30 deg off.
  Eigen::Vector3d naive = Eigen::Vector3d::Zero();
  for (const ImuSample& s : samples) naive += s.accel;
  EXPECT_GT(AngleBetween(naive, truth), 0.3);
}

TEST(AccelerometerUp, NoDirectionInFreeFall) {
  AccelerometerUp up(0.5);
  up.Add({{0, Eigen::Vector3d(0.01, 0, 0), Eigen::Vector3d::Zero()},
          {kStepNs, Eigen::Vector3d(-0.01, 0, 0), Eigen::Vector3d::Zero()}});
  EXPECT_FALSE(up.UpAt(kStepNs));
}

}  // namespace
}  // namespace bimslam::slam
