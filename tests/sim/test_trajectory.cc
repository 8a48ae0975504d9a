#include "bimslam/sim/trajectory.h"

#include <gtest/gtest.h>

#include "bimslam/core/input_error.h"
#include "bimslam/scenes/builder.h"
#include "bimslam/scenes/floor_plan.h"

namespace bimslam::sim {
namespace {

Trajectory Sample() {
  return Trajectory::Walk({{0, 0, 0}, {3, 0, 0}, {3, 2, 0}, {1, 4, 0}, {1, 4.5, 0}}, WalkOptions{});
}

TEST(Trajectory, DerivativesMatchFiniteDifferences) {
  const Trajectory t = Sample();
  const std::int64_t h = 100000;  // 0.1 ms
  Rng rng(3);
  for (int i = 0; i < 300; ++i) {
    const std::int64_t at = t.start_ns() + h + static_cast<std::int64_t>(UniformIndex(rng, t.end_ns() - t.start_ns() - 2 * h));
    const MotionState s = t.StateAt(at), before = t.StateAt(at - h), after = t.StateAt(at + h);
    const double dt = 2e-9 * h;
    // Central differences are exact to O(h^2 * third derivative): ~1e-7 here.
    EXPECT_LT(((after.T_w_c.translation() - before.T_w_c.translation()) / dt - s.velocity_w).norm(), 1e-6);
    EXPECT_LT(((after.velocity_w - before.velocity_w) / dt - s.acceleration_w).norm(), 1e-5);
    const Pose relative = before.T_w_c.Inverse() * after.T_w_c;
    const Eigen::Vector3d omega = relative.Log().tail<3>() / dt;
    EXPECT_LT((omega - s.angular_velocity_c).norm(), 1e-5);
  }
}

TEST(Trajectory, PassesThroughItsPointsAtWalkingSpeeds) {
  const std::vector<Eigen::Vector3d> points = {{0, 0, 0}, {4, 0, 0}, {4, 3, 0}};
  const WalkOptions options;
  const Trajectory t = Trajectory::Walk(points, options);
  EXPECT_NEAR(t.PathLength(), 7.0, 1e-12);
  double peak = 0.0, closest = 1e9;
  for (std::int64_t at = t.start_ns(); at <= t.end_ns(); at += 10000000) {
    const MotionState s = t.StateAt(at);
    peak = std::max(peak, s.velocity_w.head<2>().norm());
    closest = std::min(closest, (s.T_w_c.translation().head<2>() - Eigen::Vector2d(4, 0)).norm());
    EXPECT_NEAR(s.T_w_c.translation().z(), options.eye_height, options.bob_amplitude + 1e-12);
  }
  EXPECT_LE(peak, options.peak_speed + 1e-9);
  EXPECT_GT(peak, 0.95 * options.peak_speed);
  EXPECT_LT(closest, 1e-3);  // the corner is reached, not cut
  // Ends at rest at the last point.
  const MotionState end = t.StateAt(t.end_ns());
  EXPECT_LT((end.T_w_c.translation().head<2>() - Eigen::Vector2d(4, 3)).norm(), 1e-9);
  EXPECT_THROW(Trajectory::Walk({{0, 0, 0}}, options), InputError);
}

TEST(Imu, AtRestReadsMinusGravityInTheCameraFrame) {
  const Trajectory t = Sample();
  ImuProfile quiet;
  quiet.gyro_noise_density = quiet.accel_noise_density = 0.0;
  quiet.gyro_bias_random_walk = quiet.accel_bias_random_walk = 0.0;
  Rng rng(1);
  const std::vector<ImuSample> samples = SimulateImu(t, quiet, rng);
  ASSERT_GT(samples.size(), 100u);
  EXPECT_EQ(samples[1].t_ns - samples[0].t_ns, 5000000);  // 200 Hz
  // At the very start the walk is at rest: the accelerometer feels the floor push up, +g in the
  // world, which is mostly along the camera's -y (y points down).
  const MotionState s = t.StateAt(samples[0].t_ns);
  EXPECT_LT(s.acceleration_w.norm(), 1e-12);
  const Eigen::Vector3d expected = s.T_w_c.rotation().transpose() * Eigen::Vector3d(0, 0, 9.81);
  EXPECT_LT((samples[0].accel - expected).norm(), 1e-12);
  EXPECT_LT(samples[0].accel.y(), -9.0);
  EXPECT_LT((samples[0].gyro - s.angular_velocity_c).norm(), 1e-12);
}

TEST(Imu, NoiseHasTheConfiguredDensity) {
  const Trajectory t = Sample();
  ImuProfile quiet;
  quiet.gyro_noise_density = quiet.accel_noise_density = 0.0;
  quiet.gyro_bias_random_walk = quiet.accel_bias_random_walk = 0.0;
  ImuProfile noisy = quiet;
  noisy.gyro_noise_density = 2.44e-4;
  noisy.accel_noise_density = 1.47e-3;
  Rng a(1), b(2);
  const auto clean = SimulateImu(t, quiet, a), measured = SimulateImu(t, noisy, b);
  double g2 = 0.0, a2 = 0.0;
  for (size_t i = 0; i < clean.size(); ++i) {
    g2 += (measured[i].gyro - clean[i].gyro).squaredNorm();
    a2 += (measured[i].accel - clean[i].accel).squaredNorm();
  }
  const double n = 3.0 * clean.size();
  // Discrete white noise: sigma = density * sqrt(rate); n ~ 1e4 gives ~1 % sampling error.
  EXPECT_NEAR(std::sqrt(g2 / n), 2.44e-4 * std::sqrt(200.0), 0.05 * 2.44e-4 * std::sqrt(200.0));
  EXPECT_NEAR(std::sqrt(a2 / n), 1.47e-3 * std::sqrt(200.0), 0.05 * 1.47e-3 * std::sqrt(200.0));
}

// Distance in plan from p to the solid parts of a wall (its footprint minus door openings).
double DistanceToWallSolid(const bim::Wall& w, const Eigen::Vector2d& p) {
  std::vector<std::pair<double, double>> solid = {{0.0, w.length()}};
  for (const bim::Opening& o : w.openings) {
    if (o.kind != bim::OpeningKind::kDoor) continue;
    std::vector<std::pair<double, double>> next;
    for (const auto& [a, b] : solid) {
      if (o.offset > a) next.emplace_back(a, std::min(b, o.offset));
      if (o.offset + o.width < b) next.emplace_back(std::max(a, o.offset + o.width), b);
    }
    solid = next;
  }
  const Eigen::Vector2d d = w.direction().head<2>(), n = w.normal.head<2>();
  const Eigen::Vector2d rel = p - w.start.head<2>();
  const double across = std::max(0.0, std::abs(rel.dot(n)) - 0.5 * w.thickness);
  double best = 1e9;
  for (const auto& [a, b] : solid) {
    const double along = std::max({0.0, a - rel.dot(d), rel.dot(d) - b});
    best = std::min(best, std::hypot(along, across));
  }
  return best;
}

TEST(WalkThroughSpaces, VisitsEverySpaceThroughDoorCentresClearOfWalls) {
  for (const scenes::Preset& preset : scenes::Presets()) {
    const scenes::FloorPlan plan = scenes::GenerateFloorPlan(preset.plan);
    const scenes::Scene scene = scenes::BuildScene(plan.model, plan.spaces, {});
    const std::vector<Eigen::Vector3d> points = WalkThroughSpaces(scene);
    const Trajectory t = Trajectory::Walk(points, WalkOptions{});
    std::vector<bool> seen(plan.spaces.size(), false);
    double clearance = 1e9;
    for (std::int64_t at = t.start_ns(); at <= t.end_ns(); at += 50000000) {
      const Eigen::Vector2d p = t.PoseAt(at).translation().head<2>();
      for (size_t i = 0; i < plan.spaces.size(); ++i) seen[i] = seen[i] || plan.spaces[i].Contains(p);
      for (const bim::Wall& w : plan.model.walls) clearance = std::min(clearance, DistanceToWallSolid(w, p));
    }
    for (size_t i = 0; i < seen.size(); ++i) EXPECT_TRUE(seen[i]) << preset.name << " space " << i;
    EXPECT_GE(clearance, 0.3) << preset.name;
    // Every door used is passed through its centre.
    size_t door_points = 0;
    for (const bim::Wall& w : plan.model.walls) {
      for (const bim::Opening& o : w.openings) {
        if (o.kind != bim::OpeningKind::kDoor) continue;
        const Eigen::Vector2d c = (w.start + (o.offset + o.width / 2) * w.direction()).head<2>();
        for (const Eigen::Vector3d& q : points) door_points += (q.head<2>() - c).norm() < 1e-9;
      }
    }
    EXPECT_GE(door_points, 2 * (plan.spaces.size() - 1)) << preset.name;  // there and back
  }
}

}  // namespace
}  // namespace bimslam::sim

namespace bimslam::sim {
namespace {

TEST(Trajectory, ReproducesAPapersPathLengthAndDuration) {
  // office1-1 of the paper: 90 m in 670 s.
  const std::vector<Eigen::Vector3d> points = {{0, 0, 0}, {6, 0, 0}, {6, 4, 0}, {2, 4, 0}};
  const Trajectory t = Trajectory::WalkFor(points, WalkOptions{}, 90.0, 670.0);
  EXPECT_NEAR(t.PathLength(), 90.0, 1e-9);
  EXPECT_NEAR((t.end_ns() - t.start_ns()) * 1e-9, 670.0, 1e-6);
  double peak = 0.0, moving_time = 0.0;
  for (std::int64_t at = t.start_ns(); at <= t.end_ns(); at += 50000000) {
    const double speed = t.StateAt(at).velocity_w.head<2>().norm();
    peak = std::max(peak, speed);
    moving_time += speed > 0.05 ? 0.05 : 0.0;
  }
  EXPECT_LE(peak, 0.6 + 1e-9);
  EXPECT_GE(peak, 0.3 - 1e-6);
  EXPECT_LT(moving_time, 670.0);  // there are pauses
  // Faster than a person walks with a camera: refused.
  EXPECT_THROW(Trajectory::WalkFor(points, WalkOptions{}, 90.0, 100.0), InputError);
}

}  // namespace
}  // namespace bimslam::sim
