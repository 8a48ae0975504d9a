// The gyro integration between frames and its online bias estimate, on synthetic samples whose
// exact rotation is known in closed form.
#include "frontend/gyro.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

namespace bimslam::slam {
namespace {

constexpr std::int64_t kImuStepNs = 5'000'000;     // 200 Hz, the D435i's gyro rate
constexpr std::int64_t kFrameStepNs = 66'666'667;  // 15 Hz

Eigen::Matrix3d Exp(const Eigen::Vector3d& w) {
  return w.norm() < 1e-15 ? Eigen::Matrix3d::Identity()
                          : Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
}

double Angle(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle(); }

// Samples at 200 Hz in (from, to], each with rate(t).
template <typename Rate>
std::vector<ImuSample> Samples(std::int64_t from, std::int64_t to, Rate rate) {
  std::vector<ImuSample> out;
  for (std::int64_t t = (from / kImuStepNs + 1) * kImuStepNs; t <= to; t += kImuStepNs) {
    ImuSample s;
    s.t_ns = t;
    s.gyro = rate(t);
    out.push_back(s);
  }
  return out;
}

TEST(GyroIntegrator, AConstantRateGivesItsExponential) {
  const Eigen::Vector3d w(0.3, -1.2, 0.5);  // rad/s: a brisk turn
  GyroIntegrator gyro(10.0);
  std::int64_t t = 0;
  EXPECT_FALSE(gyro.Step(Samples(-kImuStepNs * 2, t, [&](std::int64_t) { return w; }), t));  // the first frame
  for (int k = 0; k < 10; ++k) {
    const std::int64_t next = t + kFrameStepNs;
    const auto R = gyro.Step(Samples(t, next, [&](std::int64_t) { return w; }), next);
    ASSERT_TRUE(R) << k;
    // Piecewise constant at a constant rate is exact: only rounding remains.
    EXPECT_LT(Angle(R->transpose() * Exp(w * (next - t) * 1e-9)), 1e-12) << k;
    t = next;
  }
}

TEST(GyroIntegrator, ARateStepInsideTheIntervalIsSplitAtTheSample) {
  // The rate changes at a sample 20 ms after the previous frame: R = Exp(w1 0.02) Exp(w2 (dt - 0.02)),
  // in that order (the body-frame rates compose on the right).
  const Eigen::Vector3d w1(0.0, 0.0, 2.0), w2(1.5, 0.0, 0.0);
  const std::int64_t change = 20'000'000;
  const auto rate = [&](std::int64_t t) { return t < change ? w1 : w2; };
  GyroIntegrator gyro(10.0);
  gyro.Step(Samples(-kImuStepNs, 0, rate), 0);
  const auto R = gyro.Step(Samples(0, kFrameStepNs, rate), kFrameStepNs);
  ASSERT_TRUE(R);
  const Eigen::Matrix3d expected = Exp(w1 * 0.02) * Exp(w2 * (kFrameStepNs - change) * 1e-9);
  EXPECT_LT(Angle(R->transpose() * expected), 1e-12);
  // The other order differs by the rotations' non-commutation, |theta1 x theta2| = 0.04 x 0.07
  // = 2.8 mrad, far above the rounding: the test tells the orders apart.
  EXPECT_GT(Angle(R->transpose() * Exp(w2 * (kFrameStepNs - change) * 1e-9) * Exp(w1 * 0.02)), 2e-3);
}

TEST(GyroIntegrator, AGapWithoutSamplesGivesNoRotation) {
  GyroIntegrator gyro(10.0);
  const auto still = [](std::int64_t) { return Eigen::Vector3d::Zero(); };
  gyro.Step(Samples(-kImuStepNs, 0, still), 0);
  // Samples stop 10 ms into the interval: 57 ms without one, beyond the 50 ms allowed.
  std::vector<ImuSample> few = Samples(0, 10'000'000, still);
  EXPECT_FALSE(gyro.Step(few, kFrameStepNs));
  // The stream resumes: the next interval is covered again.
  EXPECT_TRUE(gyro.Step(Samples(kFrameStepNs - kImuStepNs, 2 * kFrameStepNs, still), 2 * kFrameStepNs));
}

TEST(GyroIntegrator, AFrameWithoutSamplesKeepsItsOwnInterval) {
  // Frame 2 brings no samples: its whole 67 ms interval would rest on the last sample of frame
  // 1's, beyond the 50 ms allowed, so it has no rotation. Frame 3 brings its own samples, and its
  // rotation is its own interval's, not frames 2 and 3 together.
  const Eigen::Vector3d w(0.0, 0.8, 0.0);
  const auto rate = [&](std::int64_t) { return w; };
  GyroIntegrator gyro(10.0);
  gyro.Step(Samples(-kImuStepNs, 0, rate), 0);
  ASSERT_TRUE(gyro.Step(Samples(0, kFrameStepNs, rate), kFrameStepNs));
  EXPECT_FALSE(gyro.Step({}, 2 * kFrameStepNs));
  const auto R = gyro.Step(Samples(2 * kFrameStepNs - kImuStepNs, 3 * kFrameStepNs, rate), 3 * kFrameStepNs);
  ASSERT_TRUE(R);
  EXPECT_LT(Angle(R->transpose() * Exp(w * kFrameStepNs * 1e-9)), 1e-9);
}

TEST(GyroIntegrator, TheBiasIsLearntFromTheTrackedRotation) {
  // A bias of ~0.5 deg/s per axis (an uncalibrated MEMS gyro), the tracking's rotation noisy by
  // sigma = 1 mrad per frame. The estimate averages over tau = 10 s, i.e. g = dt / tau of each
  // frame's rate error (sigma / dt): its noise is (sigma / dt) sqrt(g / (2 - g)) per axis,
  // 0.9 mrad/s, and after 60 s (6 tau) e^-6 of the bias is left, 0.02 mrad/s.
  const Eigen::Vector3d bias(0.009, -0.006, 0.008);
  const auto truth = [](std::int64_t t) {
    return Eigen::Vector3d(0.4 * std::sin(t * 1e-9), 0.3, -0.2 * std::cos(2e-9 * t));
  };
  GyroIntegrator gyro(10.0);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 1e-3);
  std::int64_t t = 0;
  const auto measured_rate = [&](std::int64_t s) { return Eigen::Vector3d(truth(s) + bias); };
  gyro.Step(Samples(-kImuStepNs, t, measured_rate), t);
  for (int k = 0; k < 15 * 60; ++k) {
    const std::int64_t next = t + kFrameStepNs;
    const std::vector<ImuSample> samples = Samples(t, next, measured_rate);
    const auto R_gyro = gyro.Step(samples, next);
    ASSERT_TRUE(R_gyro);
    // The true rotation: the same piecewise-constant integration without the bias.
    Eigen::Matrix3d R_true = Eigen::Matrix3d::Identity();
    std::int64_t s = t;
    Eigen::Vector3d held = truth((t / kImuStepNs) * kImuStepNs);
    for (const ImuSample& sample : samples) {
      R_true = R_true * Exp(held * (sample.t_ns - s) * 1e-9);
      s = sample.t_ns;
      held = truth(sample.t_ns);
    }
    R_true = R_true * Exp(held * (next - s) * 1e-9);
    const Eigen::Matrix3d R_tracked = R_true * Exp(Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    gyro.Observe(R_tracked, *R_gyro, (next - t) * 1e-9);
    t = next;
  }
  const double dt = kFrameStepNs * 1e-9, g = dt / 10.0;
  const double sigma = 1e-3 / dt * std::sqrt(g / (2.0 - g));
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(gyro.bias()[i], bias[i], 4.0 * sigma + 1e-4) << i;
  // A frame whose tracked rotation is far off (a wrong match) does not move the estimate.
  const Eigen::Vector3d before = gyro.bias();
  gyro.Observe(Exp(Eigen::Vector3d(0.1, 0, 0)), Eigen::Matrix3d::Identity(), dt);
  EXPECT_EQ(gyro.bias(), before);
}

}  // namespace
}  // namespace bimslam::slam
