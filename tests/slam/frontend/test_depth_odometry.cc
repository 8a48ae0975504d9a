// The dead-reckoning odometry on synthetic RGB-D frames of a room corner (two walls and the
// floor, which fix all six degrees of freedom), rendered exactly by ray casting.
#include "frontend/depth_odometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace bimslam::slam {
namespace {

CameraModel Camera() {
  CameraModel c;
  c.width = 424;
  c.height = 240;
  c.fx = c.fy = 307.5;
  c.cx = 211.5;
  c.cy = 119.5;
  return c;
}

// World z up; walls x = 3 and y = 2.5, floor z = 0. Colour: a smooth pattern painted on the
// surfaces (so the photometric term has gradients to use, as plaster and concrete do).
struct Plane3 {
  Eigen::Vector3d n;
  double d;  // n.p = d
};
const std::vector<Plane3> kCorner = {
    {Eigen::Vector3d::UnitX(), 3.0}, {Eigen::Vector3d::UnitY(), 2.5}, {Eigen::Vector3d::UnitZ(), 0.0}};

RgbdFrame Render(const CameraModel& c, const Pose& T_w_c, const std::vector<Plane3>& planes = kCorner) {
  RgbdFrame f;
  f.colour = Image<Rgb8>(c.width, c.height);
  f.depth = Image<float>(c.width, c.height);
  const Eigen::Vector3d o = T_w_c.translation();
  for (int v = 0; v < c.height; ++v) {
    for (int u = 0; u < c.width; ++u) {
      const Eigen::Vector3d ray_c((u - c.cx) / c.fx, (v - c.cy) / c.fy, 1.0);
      const Eigen::Vector3d ray_w = T_w_c.rotation() * ray_c;
      double best = std::numeric_limits<double>::infinity();
      for (const Plane3& p : planes) {
        const double denom = p.n.dot(ray_w);
        if (std::abs(denom) < 1e-9) continue;
        const double s = (p.d - p.n.dot(o)) / denom;
        if (s > 0.0 && s < best) best = s;
      }
      const Eigen::Vector3d x = o + best * ray_w;
      f.depth(u, v) = std::isfinite(best) ? static_cast<float>(best) : std::numeric_limits<float>::quiet_NaN();
      const double shade = 128.0 + 60.0 * std::sin(7.0 * x.x() + 3.0 * x.z()) * std::cos(5.0 * x.y() + 2.0 * x.z());
      const auto g = static_cast<std::uint8_t>(std::clamp(shade, 0.0, 255.0));
      f.colour(u, v) = Rgb8{g, g, g};
    }
  }
  return f;
}

// Looking into the corner from 1.5 m height, slightly down: both walls and the floor in view.
Pose Start() {
  const Eigen::Vector3d forward = Eigen::Vector3d(1.0, 0.8, -0.25).normalized();
  const Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d R;
  R << right, down, forward;
  return Pose(R, Eigen::Vector3d(0.5, 0.3, 1.5));
}

TEST(DepthOdometry, RecoversAHandheldStepInACorner) {
  const CameraModel c = Camera();
  const Pose T_w_a = Start();
  // 3 cm and 2 degrees: a brisk handheld step between two frames at 15 Hz.
  const Pose step(
      Eigen::Quaterniond(Eigen::AngleAxisd(2.0 * M_PI / 180.0, Eigen::Vector3d(0.2, 1.0, 0.1).normalized())),
      Eigen::Vector3d(0.02, -0.01, 0.02));
  const Pose T_w_b = T_w_a * step;
  DeadReckoningOptions options;
  DepthOdometry odometry(c, options);
  odometry.Push(Render(c, T_w_a));
  EXPECT_FALSE(odometry.Motion(Pose()));  // one frame only
  odometry.Push(Render(c, T_w_b));
  const auto T_b_a = odometry.Motion(Pose());
  ASSERT_TRUE(T_b_a);
  const Pose truth = T_w_b.Inverse() * T_w_a;
  const Pose error = *T_b_a * truth.Inverse();
  // Exact depth of three planes at 212x120: the solver converges to its own stopping tolerance,
  // far below the millimetres of the sensor's noise; 2 mm and 0.1 degree leave it room.
  EXPECT_LT(error.translation().norm(), 0.002);
  EXPECT_LT(Eigen::AngleAxisd(error.quaternion()).angle(), 0.1 * M_PI / 180.0);
}

TEST(DepthOdometry, RejectsAStepNoHandheldCameraMakes) {
  const CameraModel c = Camera();
  DeadReckoningOptions options;
  options.max_step_m = 0.01;  // the 3 cm step below is then "too far"
  DepthOdometry odometry(c, options);
  odometry.Push(Render(c, Start()));
  const Pose step(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.03, 0.0, 0.0));
  odometry.Push(Render(c, Start() * step));
  EXPECT_FALSE(odometry.Motion(Pose()));
}

TEST(DepthOdometry, RefusesAViewOfOneWall) {
  // Facing the wall x = 3 alone: sliding along it or turning about its normal changes nothing
  // in the depth, so no step can be measured, however well ICP converges.
  const CameraModel c = Camera();
  Eigen::Matrix3d R;
  R << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // looking along +x, upright
  const Pose T_w_a(R, Eigen::Vector3d(1.0, 0.0, 1.5));
  const std::vector<Plane3> wall = {{Eigen::Vector3d::UnitX(), 3.0}};
  DepthOdometry odometry(c, DeadReckoningOptions{});
  odometry.Push(Render(c, T_w_a, wall));
  const Pose step(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.02, 0.0, 0.0));
  odometry.Push(Render(c, T_w_a * step, wall));
  EXPECT_FALSE(odometry.Motion(Pose()));
  // The same step in the corner is measured (the stability test is what refused it above).
  odometry.Push(Render(c, Start()));
  odometry.Push(Render(c, Start() * step));
  EXPECT_TRUE(odometry.Motion(Pose()));
}

// The D435i's depth noise at 424x240, sigma_z = 0.0075 z^2, added with a fixed seed.
RgbdFrame Noisy(RgbdFrame f, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  for (int v = 0; v < f.depth.height(); ++v) {
    for (int u = 0; u < f.depth.width(); ++u) {
      const double z = f.depth(u, v);
      if (std::isfinite(z)) f.depth(u, v) = static_cast<float>(z + 0.0075 * z * z * unit(rng));
    }
  }
  return f;
}

TEST(DepthOdometry, TheStabilityTestHoldsUnderTheSensorsNoise) {
  const CameraModel c = Camera();
  const Pose step(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.02, 0.0, 0.01));
  DepthOdometry odometry(c, DeadReckoningOptions{});
  odometry.Push(Noisy(Render(c, Start()), 1));
  odometry.Push(Noisy(Render(c, Start() * step), 2));
  const auto corner = odometry.Motion(Pose());
  ASSERT_TRUE(corner);
  // ~25k points of 2-7 cm noise each: the step is still found to a few millimetres.
  EXPECT_LT((*corner * Start().Inverse() * (Start() * step)).translation().norm(), 0.01);
  Eigen::Matrix3d R;
  R << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const Pose T_w_a(R, Eigen::Vector3d(1.0, 0.0, 1.5));
  const std::vector<Plane3> wall = {{Eigen::Vector3d::UnitX(), 3.0}};
  odometry.Push(Noisy(Render(c, T_w_a, wall), 3));
  odometry.Push(Noisy(Render(c, T_w_a * step, wall), 4));
  EXPECT_FALSE(odometry.Motion(Pose()));
}

TEST(DepthOdometry, FailsWithoutDepth) {
  const CameraModel c = Camera();
  DepthOdometry odometry(c, DeadReckoningOptions{});
  RgbdFrame blank = Render(c, Start());
  for (int v = 0; v < c.height; ++v) {
    for (int u = 0; u < c.width; ++u) blank.depth(u, v) = std::numeric_limits<float>::quiet_NaN();
  }
  odometry.Push(blank);
  odometry.Push(blank);
  EXPECT_FALSE(odometry.Motion(Pose()));
}

// Up from the level surfaces: the floor of the corner, seen by a camera pitched down and rolled
// as a hand holds it, with the D435i's depth noise (sigma_z = 0.0075 z^2 at 424x240). Each
// 16x16 cell's normal is good to about a degree; the mean of the floor's ~100 cells to a tenth.
TEST(UpFromLevelSurfaces, FindsTheFloorsNormalAndNothingWithoutALevelSurface) {
  const CameraModel c = Camera();
  const Pose rolled(Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ())), Eigen::Vector3d::Zero());
  const Pose T_w_c = Start() * rolled;
  RgbdFrame frame = Render(c, T_w_c);
  std::mt19937 rng(5);
  for (int v = 0; v < c.height; ++v) {
    for (int u = 0; u < c.width; ++u) {
      const float z = frame.depth(u, v);
      frame.depth(u, v) = z + static_cast<float>(0.0075 * z * z * std::normal_distribution<double>()(rng));
    }
  }
  const GravityOptions options;
  const Eigen::Vector3d upright(0, -1, 0);
  const auto find = [&](const RgbdFrame& f) {
    return UpFromLevelSurfaces(f, c, options, upright, options.max_tilt_deg);
  };
  const std::optional<Eigen::Vector3d> up = find(frame);
  ASSERT_TRUE(up);
  const Eigen::Vector3d truth = T_w_c.rotation().transpose() * Eigen::Vector3d::UnitZ();
  EXPECT_LT(std::acos(std::min(1.0, up->dot(truth))), 0.5 * M_PI / 180.0)
      << up->transpose() << " vs " << truth.transpose();
  // Two walls and no floor: nothing level in view.
  const std::vector<Plane3> walls(kCorner.begin(), kCorner.begin() + 2);
  EXPECT_FALSE(find(Render(c, T_w_c, walls)));
  // The floor seen by a camera rolled 60 degrees is not taken for level: a hand does not hold it so.
  const Pose on_side(Eigen::Quaterniond(Eigen::AngleAxisd(60.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ())),
                     Eigen::Vector3d::Zero());
  EXPECT_FALSE(find(Render(c, Start() * on_side, {kCorner[2]})));
}

// The sigma that comes with the up is the scale of its error: over noise draws, the error's RMS
// per axis is within a factor of two of the mean sigma (here 1.6 times it: the 5 deg trim
// narrows the kept cells' scatter more than the mean's error, and the depth noise's second-order
// bias, 0.3 deg here, is in the error and not in the scatter). A sigma that forgot the number
// of cells (about a hundred) would be ten times too small. The floor of the sigma (slabs are not
// perfectly level) is what it cannot go under.
TEST(UpFromLevelSurfaces, ItsSigmaIsTheScatterOfTheUp) {
  const CameraModel c = Camera();
  const Pose rolled(Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ())), Eigen::Vector3d::Zero());
  const Pose T_w_c = Start() * rolled;
  const RgbdFrame clean = Render(c, T_w_c);
  const Eigen::Vector3d truth = T_w_c.rotation().transpose() * Eigen::Vector3d::UnitZ();
  GravityOptions options;
  options.level_sigma_floor_deg = 1e-6;
  double squared = 0.0, sigmas = 0.0;
  constexpr int kDraws = 40;
  for (int draw = 0; draw < kDraws; ++draw) {
    RgbdFrame frame = clean;
    std::mt19937 rng(100 + draw);
    for (int v = 0; v < c.height; ++v) {
      for (int u = 0; u < c.width; ++u) {
        const float z = frame.depth(u, v);
        frame.depth(u, v) = z + static_cast<float>(0.0075 * z * z * std::normal_distribution<double>()(rng));
      }
    }
    double sigma = 0.0;
    const auto up = UpFromLevelSurfaces(frame, c, options, truth, options.level_max_deg, &sigma);
    ASSERT_TRUE(up) << "draw " << draw;
    squared += 0.5 * up->cross(truth).squaredNorm();  // per axis
    sigmas += sigma;
  }
  const double rms = std::sqrt(squared / kDraws), mean_sigma = sigmas / kDraws;
  EXPECT_GT(rms / mean_sigma, 0.5) << rms << " vs " << mean_sigma;
  EXPECT_LT(rms / mean_sigma, 2.0) << rms << " vs " << mean_sigma;
  double floored = 0.0;
  ASSERT_TRUE(UpFromLevelSurfaces(clean, c, GravityOptions{}, truth, 20.0, &floored));
  EXPECT_DOUBLE_EQ(floored, GravityOptions{}.level_sigma_floor_deg * M_PI / 180.0);
}

// With the accelerometer's up as the prior the floor is searched around it, not around upright:
// the camera rolled 60 deg finds the floor from an accelerometer 5 deg off (the BMI055's
// typical zero-g offset tilts it by ~4 deg), to the floor's precision, not the prior's.
TEST(UpFromLevelSurfaces, SearchesAroundThePriorUp) {
  const CameraModel c = Camera();
  const Pose on_side(Eigen::Quaterniond(Eigen::AngleAxisd(60.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ())),
                     Eigen::Vector3d::Zero());
  const Pose T_w_c = Start() * on_side;
  const RgbdFrame floor = Render(c, T_w_c, {kCorner[2]});
  const Eigen::Vector3d truth = T_w_c.rotation().transpose() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d axis = truth.unitOrthogonal();
  const Eigen::Vector3d accelerometer = Eigen::AngleAxisd(5.0 * M_PI / 180.0, axis) * truth;
  const GravityOptions options;
  const std::optional<Eigen::Vector3d> up =
      UpFromLevelSurfaces(floor, c, options, accelerometer, options.max_accelerometer_error_deg);
  ASSERT_TRUE(up);
  EXPECT_LT(std::acos(std::min(1.0, up->dot(truth))), 0.1 * M_PI / 180.0);
  // A prior far off the floor's normal finds nothing level near it.
  const Eigen::Vector3d wrong = Eigen::AngleAxisd(30.0 * M_PI / 180.0, axis) * truth;
  EXPECT_FALSE(UpFromLevelSurfaces(floor, c, options, wrong, options.max_accelerometer_error_deg));
}

}  // namespace
}  // namespace bimslam::slam
