#include "bimslam/sim/trajectory.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

#include "bimslam/core/input_error.h"
#include "bimslam/scenes/builder.h"
#include "bimslam/scenes/floor_plan.h"
#include "bimslam/sim/building.h"
#include "support/test_support.h"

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
    const std::int64_t at =
        t.start_ns() + h + static_cast<std::int64_t>(UniformIndex(rng, t.end_ns() - t.start_ns() - 2 * h));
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

// The old walks went corner to corner in straight moves; now corners are rounded by blends
// that cut them by at most corner_cut_m, so the path is shorter and passes near (not through)
// the corner.
TEST(Trajectory, RoundsCornersSmoothlyAtWalkingSpeeds) {
  const std::vector<Eigen::Vector3d> points = {{0, 0, 0}, {4, 0, 0}, {4, 3, 0}};
  const WalkOptions options;
  const Trajectory t = Trajectory::Walk(points, options);
  EXPECT_LT(t.PathLength(), 7.0 - 0.1);
  EXPECT_GT(t.PathLength(), 7.0 - 2.0 * options.corner_cut_m);
  double peak = 0.0, closest = 1e9, jump = 0.0;
  Eigen::Vector3d previous_a = t.StateAt(t.start_ns()).acceleration_w;
  for (std::int64_t at = t.start_ns(); at <= t.end_ns(); at += 1000000) {
    const MotionState s = t.StateAt(at);
    peak = std::max(peak, s.velocity_w.head<2>().norm());
    closest = std::min(closest, (s.T_w_c.translation().head<2>() - Eigen::Vector2d(4, 0)).norm());
    // Bob grows with the speed: bob_amplitude at 0.45 m/s.
    EXPECT_NEAR(s.T_w_c.translation().z(), options.eye_height, options.bob_amplitude * 0.6 / 0.45 + 1e-12);
    // C2: the acceleration is continuous (no jumps between 1 ms samples, also where a blend
    // meets a straight and where a speed ramp starts).
    jump = std::max(jump, (s.acceleration_w.head<2>() - previous_a.head<2>()).norm());
    previous_a = s.acceleration_w;
  }
  EXPECT_LE(peak, 0.6 + 1e-9);
  EXPECT_GT(peak, 0.3);
  EXPECT_GT(closest, 0.05);  // the corner is cut ...
  EXPECT_LT(closest, 0.5);   // ... but not by much
  EXPECT_LT(jump, 0.01);
  // Ends at rest at the last point.
  const MotionState end = t.StateAt(t.end_ns());
  EXPECT_LT((end.T_w_c.translation().head<2>() - Eigen::Vector2d(4, 3)).norm(), 1e-9);
  EXPECT_LT(end.velocity_w.norm(), 1e-12);
  EXPECT_THROW(Trajectory::Walk({{0, 0, 0}}, options), InputError);
  // A turn back is a stop with a turn on the spot: the walk reaches the point.
  const Trajectory back = Trajectory::Walk({{0, 0, 0}, {3, 0, 0}, {0, 0.2, 0}}, options);
  double reach = 0.0;
  for (std::int64_t at = back.start_ns(); at <= back.end_ns(); at += 10000000) {
    reach = std::max(reach, back.PoseAt(at).translation().x());
  }
  EXPECT_NEAR(reach, 3.0, 1e-9);
}

// A perfect IMU: no noise, no bias.
ImuProfile Quiet() {
  ImuProfile quiet;
  quiet.gyro_noise_density = quiet.accel_noise_density = 0.0;
  quiet.gyro_bias_random_walk = quiet.accel_bias_random_walk = 0.0;
  quiet.accel_bias_sigma = quiet.gyro_bias_sigma = 0.0;
  return quiet;
}

TEST(Imu, AtRestReadsMinusGravityInTheCameraFrame) {
  const Trajectory t = Sample();
  const ImuProfile quiet = Quiet();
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
  const ImuProfile quiet = Quiet();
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

// The turn-on bias over many runs: each of n draws per sensor is N(0, sigma), so the sample
// mean has a standard error of sigma / sqrt(n) and the sample standard deviation one of
// sigma / sqrt(2 (n - 1)); both are held to four standard errors (a false failure once in
// ~16000 runs of the test).
TEST(Imu, TurnOnBiasIsDrawnPerRunWithTheProfilesSigma) {
  const ImuProfile profile;  // the BMI055's 70 mg and 1 deg/s
  constexpr int kRuns = 2000;
  std::vector<double> accel, gyro;
  for (int seed = 1; seed <= kRuns; ++seed) {
    Rng rng(static_cast<std::uint64_t>(seed));
    const ImuBias b = DrawTurnOnBias(profile, rng);
    for (int k = 0; k < 3; ++k) {
      accel.push_back(b.accel[k]);
      gyro.push_back(b.gyro[k]);
    }
  }
  const auto expect_normal = [](const std::vector<double>& x, double sigma, const char* what) {
    const double n = static_cast<double>(x.size());
    double sum = 0.0, sum2 = 0.0;
    for (const double v : x) sum += v;
    const double mean = sum / n;
    for (const double v : x) sum2 += (v - mean) * (v - mean);
    const double sd = std::sqrt(sum2 / (n - 1.0));
    EXPECT_NEAR(mean, 0.0, 4.0 * sigma / std::sqrt(n)) << what;
    EXPECT_NEAR(sd, sigma, 4.0 * sigma / std::sqrt(2.0 * (n - 1.0))) << what;
  };
  expect_normal(accel, profile.accel_bias_sigma, "accelerometer");
  expect_normal(gyro, profile.gyro_bias_sigma, "gyroscope");

  // Same seed, same bias; another seed, another.
  Rng a(7), b(7), c(8);
  const ImuBias first = DrawTurnOnBias(profile, a), again = DrawTurnOnBias(profile, b),
                other = DrawTurnOnBias(profile, c);
  EXPECT_EQ(first.accel, again.accel);
  EXPECT_EQ(first.gyro, again.gyro);
  EXPECT_NE(first.accel, other.accel);
  EXPECT_NE(first.gyro, other.gyro);
}

// SimulateImu draws the turn-on bias first from its rng and adds it to every sample (here with
// no noise and no random walk, so the offset from a perfect IMU is the bias itself).
TEST(Imu, SamplesCarryTheRunsTurnOnBias) {
  const Trajectory t = Sample();
  ImuProfile biased = Quiet();
  biased.accel_bias_sigma = 0.5;
  biased.gyro_bias_sigma = 0.01;
  Rng clean_rng(3), biased_rng(11), draw_rng(11);
  const auto clean = SimulateImu(t, Quiet(), clean_rng), measured = SimulateImu(t, biased, biased_rng);
  const ImuBias expected = DrawTurnOnBias(biased, draw_rng);
  ASSERT_EQ(clean.size(), measured.size());
  for (const size_t i : {size_t{0}, clean.size() / 2, clean.size() - 1}) {
    EXPECT_LT((measured[i].accel - clean[i].accel - expected.accel).norm(), 1e-12) << i;
    EXPECT_LT((measured[i].gyro - clean[i].gyro - expected.gyro).norm(), 1e-12) << i;
  }
  EXPECT_GT(expected.accel.norm(), 0.0);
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

// Only the named spaces are walked through, and a single space is walked round inside its walls.
TEST(WalkThroughSpaces, NamedSpacesOnly) {
  const scenes::FloorPlan plan = scenes::GenerateFloorPlan(scenes::FindPreset("office1").plan);
  const scenes::Scene scene = scenes::BuildScene(plan.model, plan.spaces, {});
  const auto spaces_walked = [&](const std::vector<std::string>& only) {
    const Trajectory t = Trajectory::Walk(WalkThroughSpaces(scene, only), WalkOptions{});
    std::set<std::string> walked;
    for (std::int64_t at = t.start_ns(); at <= t.end_ns(); at += 50000000) {
      const Eigen::Vector2d p = t.PoseAt(at).translation().head<2>();
      for (const scenes::Space& s : plan.spaces) {
        if (s.Contains(p)) walked.insert(s.name);
      }
    }
    return walked;
  };
  EXPECT_EQ(spaces_walked({"corridor", "room 3"}), (std::set<std::string>{"corridor", "room 3"}));
  EXPECT_EQ(spaces_walked({"room 2"}), (std::set<std::string>{"room 2"}));
  // The round of a single space keeps a metre inside (a quarter of its size where narrower).
  const std::vector<Eigen::Vector3d> round = WalkThroughSpaces(scene, {"room 2"});
  const scenes::Space& room = plan.spaces[1];
  ASSERT_EQ(room.name, "room 2");
  for (const Eigen::Vector3d& p : round) {
    const Eigen::Vector2d margin = (p.head<2>() - room.min).cwiseMin(room.max - p.head<2>());
    EXPECT_NEAR(margin.minCoeff(), std::min(1.0, (room.max - room.min).minCoeff() / 4), 1e-9);
  }
  // Unknown names and rooms with no door between them (their doors open onto the corridor).
  bimslam::testing::ExpectInputError([&] { WalkThroughSpaces(scene, {"room 9"}); }, scene.plan.source, 0, "spaces",
                                     "no space 'room 9'", "room 9");
  bimslam::testing::ExpectInputError(
      [&] {
        WalkThroughSpaces(scene, {"room 1", "room 2"});
      },
      scene.plan.source, 0, "spaces", "not connected", "room 1 and room 2");
}

}  // namespace
}  // namespace bimslam::sim

namespace bimslam::sim {
namespace {

// Speeds of a walk sampled every 10 ms: at most 0.6 m/s, and below 0.1 m/s only while
// starting or stopping (within 2 s of standing still).
void ExpectHandheldSpeeds(const Trajectory& t, const std::string& what) {
  std::vector<std::int64_t> rest;
  std::vector<std::pair<std::int64_t, double>> samples;
  for (std::int64_t at = t.start_ns(); at <= t.end_ns(); at += 10000000) {
    const double speed = t.StateAt(at).velocity_w.head<2>().norm();
    samples.emplace_back(at, speed);
    if (speed < 1e-3) rest.push_back(at);
  }
  ASSERT_FALSE(rest.empty()) << what;
  double peak = 0.0;
  int slow = 0;
  for (const auto& [at, speed] : samples) {
    peak = std::max(peak, speed);
    if (speed < 1e-3 || speed >= 0.1) continue;
    const auto it = std::lower_bound(rest.begin(), rest.end(), at);
    std::int64_t gap = INT64_MAX;
    if (it != rest.end()) gap = *it - at;
    if (it != rest.begin()) gap = std::min(gap, at - *std::prev(it));
    slow += gap > 2000000000;
  }
  EXPECT_LE(peak, 0.6 + 1e-9) << what;
  EXPECT_EQ(slow, 0) << what << ": slower than 0.1 m/s away from a stop";
}

// The old walk chose a peak speed of 0.3-0.6 m/s for WalkFor; now the cruise is 0.15-0.6 m/s
// with about a fifth of the time left for pauses.
TEST(Trajectory, ReproducesAPapersPathLengthAndDuration) {
  // office1-1 of the paper: 90 m in 670 s.
  const std::vector<Eigen::Vector3d> points = {{0, 0, 0}, {6, 0, 0}, {6, 4, 0}, {2, 4, 0}};
  const Trajectory t = Trajectory::WalkFor(points, WalkOptions{}, 90.0, 670.0);
  EXPECT_NEAR(t.PathLength(), 90.0, 1e-9);
  EXPECT_NEAR((t.end_ns() - t.start_ns()) * 1e-9, 670.0, 1e-6);
  double moving_time = 0.0;
  for (std::int64_t at = t.start_ns(); at <= t.end_ns(); at += 50000000) {
    moving_time += t.StateAt(at).velocity_w.head<2>().norm() > 0.05 ? 0.05 : 0.0;
  }
  EXPECT_LT(moving_time, 0.9 * 670.0);  // there are pauses
  EXPECT_GT(moving_time, 0.5 * 670.0);
  ExpectHandheldSpeeds(t, "office1-1");
  // Faster than a person walks with a camera: refused, saying how much of the time turning takes.
  bimslam::testing::ExpectInputError(
      [&] { Trajectory::WalkFor(points, WalkOptions{}, 90.0, 100.0); }, "walk", 0, "",
      "walking 90 m in 100 s needs more than a handheld walk's 0.6 m/s: its turns alone take", "90 m in 100 s");
  // A brisk one needs the top speed, a short one is exact too.
  const Trajectory brisk = Trajectory::WalkFor(points, WalkOptions{}, 40.0, 110.0);
  EXPECT_NEAR(brisk.PathLength(), 40.0, 1e-9);
  EXPECT_NEAR((brisk.end_ns() - brisk.start_ns()) * 1e-9, 110.0, 1e-6);
  ExpectHandheldSpeeds(brisk, "brisk");
  const Trajectory tiny = Trajectory::WalkFor(points, WalkOptions{}, 0.8, 8.0);
  EXPECT_NEAR(tiny.PathLength(), 0.8, 1e-9);
}

}  // namespace
}  // namespace bimslam::sim

namespace bimslam::sim {
namespace {

struct PresetScene {
  std::string name;
  scenes::FloorPlan plan;
  scenes::Scene scene;
};

const std::vector<PresetScene>& PresetScenes() {
  static const std::vector<PresetScene> scenes = [] {
    std::vector<PresetScene> out;
    for (const scenes::Preset& preset : scenes::Presets()) {
      scenes::FloorPlan plan = scenes::GenerateFloorPlan(preset.plan);
      scenes::Scene scene = scenes::BuildScene(plan.model, plan.spaces, {});
      out.push_back({preset.name, std::move(plan), std::move(scene)});
    }
    return out;
  }();
  return scenes;
}

// The first surface a ray meets in the scene's meshes (Moeller-Trumbore), or nullptr.
const scenes::Mesh* FirstHit(const scenes::Scene& scene, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                             double* distance) {
  const scenes::Mesh* best = nullptr;
  *distance = 1e9;
  for (const scenes::Mesh& mesh : scene.meshes) {
    for (const auto& tri : mesh.triangles) {
      const Eigen::Vector3d a = mesh.positions[tri[0]].cast<double>(), b = mesh.positions[tri[1]].cast<double>(),
                            c = mesh.positions[tri[2]].cast<double>();
      const Eigen::Vector3d e1 = b - a, e2 = c - a, p = d.cross(e2);
      const double det = e1.dot(p);
      if (std::abs(det) < 1e-12) continue;
      const Eigen::Vector3d s = o - a;
      const double u = s.dot(p) / det;
      if (u < 0.0 || u > 1.0) continue;
      const Eigen::Vector3d q = s.cross(e1);
      const double v = d.dot(q) / det;
      if (v < 0.0 || u + v > 1.0) continue;
      const double t = e2.dot(q) / det;
      if (t > 1e-6 && t < *distance) {
        *distance = t;
        best = &mesh;
      }
    }
  }
  return best;
}

void ExpectExactDerivatives(const Trajectory& t, const std::vector<std::int64_t>& times, const std::string& what) {
  const std::int64_t h = 100000;  // 0.1 ms
  double worst_v = 0.0, worst_a = 0.0, worst_w = 0.0;
  for (std::int64_t at : times) {
    at = std::clamp(at, t.start_ns() + h, t.end_ns() - h);
    const MotionState s = t.StateAt(at), before = t.StateAt(at - h), after = t.StateAt(at + h);
    const double dt = 2e-9 * h;
    worst_v = std::max(worst_v, ((after.T_w_c.translation() - before.T_w_c.translation()) / dt - s.velocity_w).norm());
    worst_a = std::max(worst_a, ((after.velocity_w - before.velocity_w) / dt - s.acceleration_w).norm());
    const Pose relative = before.T_w_c.Inverse() * after.T_w_c;
    worst_w = std::max(worst_w, (relative.Log().tail<3>() / dt - s.angular_velocity_c).norm());
  }
  EXPECT_LT(worst_v, 1e-6) << what;
  EXPECT_LT(worst_a, 1e-5) << what;
  EXPECT_LT(worst_w, 1e-5) << what;
}

// A turn on the spot rises to peak_turn_rate over a second, turns at that rate, and falls
// back over a second, as a person turns: the rate never exceeds it, and the turn takes the
// angle over the rate plus one ramp.
TEST(Trajectory, TurnsOnTheSpotAtASteadyRate) {
  WalkOptions options;
  options.peak_turn_rate = 0.3;
  options.look_amplitude = 0.0;
  options.gaze_wander_rate = 0.0;
  options.sway_amplitude = 0.0;
  const Trajectory back = Trajectory::Walk({{0, 0, 0}, {3, 0, 0}, {0, 0.2, 0}}, options);
  const double angle = std::abs(std::atan2(0.2, -3.0));  // the turn at (3, 0): back towards (0, 0.2)
  double peak = 0.0, at_rate = 0.0;
  const std::int64_t step = 1000000;
  for (std::int64_t at = back.start_ns(); at <= back.end_ns(); at += step) {
    const MotionState s = back.StateAt(at);
    if (s.velocity_w.norm() > 1e-9) continue;  // the turn on the spot only
    const double rate = s.angular_velocity_c.norm();
    peak = std::max(peak, rate);
    if (rate > options.peak_turn_rate * (1.0 - 1e-9)) at_rate += step * 1e-9;
  }
  EXPECT_LE(peak, options.peak_turn_rate * (1.0 + 1e-9));
  // At the rate for the turn's duration, angle / rate + 1 s (each 1 s ramp turns half of what
  // the rate would in it), less its two ramps.
  EXPECT_NEAR(at_rate, angle / options.peak_turn_rate - 1.0, 0.01);
}

// With the hand's wander and the gaze seek off, the camera as a whole (the way's turns and the
// look-arounds together) turns no faster than peak_turn_rate.
TEST(Trajectory, LookAroundsKeepTheCameraWithinThePeakTurnRate) {
  WalkOptions options;
  options.peak_turn_rate = 0.3;
  options.gaze_wander_rate = 0.0;
  options.gaze_seek = 0.0;
  options.sway_amplitude = 0.0;
  for (const PresetScene& p : PresetScenes()) {
    const Trajectory t = Trajectory::WalkFor(WalkThroughSpaces(p.scene), options, 40.0, 240.0, 0, &p.scene);
    ASSERT_FALSE(t.LookArounds().empty()) << p.name;
    double peak = 0.0;
    for (std::int64_t at = t.start_ns(); at <= t.end_ns(); at += 10000000) {
      // The yaw rate: the angular velocity about the world's vertical.
      const MotionState s = t.StateAt(at);
      peak = std::max(peak, std::abs((s.T_w_c.rotation() * s.angular_velocity_c).z()));
    }
    // The looks are checked every 50 ms, between which an aimed look's rate can creep up.
    EXPECT_LE(peak, options.peak_turn_rate * 1.02) << p.name;
  }
}

TEST(Trajectory, DerivativesAreExactAlongWholeSceneWalks) {
  const PresetScene& p = PresetScenes().front();
  const Trajectory walk = Trajectory::Walk(WalkThroughSpaces(p.scene), WalkOptions{}, 0, 0.0, &p.scene);
  const Trajectory timed = Trajectory::WalkFor(WalkThroughSpaces(p.scene), WalkOptions{}, 60.0, 400.0, 0, &p.scene);
  for (const Trajectory* t : {&walk, &timed}) {
    // Every 37 ms from start to end, and around every stop and look-around boundary.
    std::vector<std::int64_t> times;
    for (std::int64_t at = t->start_ns(); at <= t->end_ns(); at += 37000000) times.push_back(at);
    for (const auto& [a, b] : t->Stops()) {
      for (const std::int64_t e : {a, b}) times.insert(times.end(), {e - 300000, e + 300000});
    }
    for (const LookAround& l : t->LookArounds()) {
      for (const std::int64_t e : {l.start_ns, l.hold_start_ns, l.hold_end_ns, l.end_ns}) {
        times.insert(times.end(), {e - 300000, e + 300000});
      }
    }
    ExpectExactDerivatives(*t, times, t == &walk ? "walk" : "timed walk");
    EXPECT_FALSE(t->LookArounds().empty());
  }
}

TEST(WalkThroughSpaces, SceneWalksKeepClearOfWallsAndPassDoorCentres) {
  for (const PresetScene& p : PresetScenes()) {
    const std::vector<Eigen::Vector3d> points = WalkThroughSpaces(p.scene);
    const Trajectory walk = Trajectory::Walk(points, WalkOptions{}, 0, 0.0, &p.scene);
    const Trajectory timed = Trajectory::WalkFor(points, WalkOptions{}, 50.0, 300.0, 0, &p.scene);
    for (const Trajectory* t : {&walk, &timed}) {
      const std::string what = p.name + (t == &walk ? " walk" : " timed walk");
      std::vector<Eigen::Vector2d> path;
      double clearance = 1e9;
      for (std::int64_t at = t->start_ns(); at <= t->end_ns(); at += 10000000) {
        path.push_back(t->PoseAt(at).translation().head<2>());
        for (const bim::Wall& w : p.plan.model.walls)
          clearance = std::min(clearance, DistanceToWallSolid(w, path.back()));
      }
      EXPECT_GE(clearance, 0.3) << what;
      ExpectHandheldSpeeds(*t, what);
      // Every door centre among the waypoints that the walk gets to is passed within 3 cm.
      for (const bim::Wall& w : p.plan.model.walls) {
        for (const bim::Opening& o : w.openings) {
          if (o.kind != bim::OpeningKind::kDoor) continue;
          const Eigen::Vector2d c = (w.start + (o.offset + o.width / 2) * w.direction()).head<2>();
          bool waypoint = false;
          for (const Eigen::Vector3d& q : points) waypoint = waypoint || (q.head<2>() - c).norm() < 1e-9;
          if (!waypoint) continue;
          double closest = 1e9;
          for (const Eigen::Vector2d& q : path) closest = std::min(closest, (q - c).norm());
          if (t == &walk) {
            EXPECT_LT(closest, 0.03) << what << " door " << o.id;
          } else if (closest < 0.5) {  // the timed walk may end before it gets to every door
            EXPECT_LT(closest, 0.03) << what << " door " << o.id;
          }
        }
      }
    }
    EXPECT_NEAR(timed.PathLength(), 50.0, 1e-9) << p.name;
    EXPECT_NEAR((timed.end_ns() - timed.start_ns()) * 1e-9, 300.0, 1e-6) << p.name;
  }
}

TEST(Trajectory, LooksAroundAtTheWallsOfTheScene) {
  // The look-arounds alone: without the hand's wander and the gaze seek, which move the gaze
  // off the target by design.
  WalkOptions options;
  options.gaze_wander_rate = 0.0;
  options.gaze_seek = 0.0;
  for (const PresetScene& p : PresetScenes()) {
    const Trajectory t = Trajectory::Walk(WalkThroughSpaces(p.scene), options, 0, 0.0, &p.scene);
    const std::vector<LookAround> looks = t.LookArounds();
    const double duration = (t.end_ns() - t.start_ns()) * 1e-9;
    EXPECT_GE(looks.size(), static_cast<size_t>(duration / (3.0 * WalkOptions{}.look_period_s))) << p.name;
    int samples = 0, on_wall = 0;
    double turned = 0.0;
    for (const LookAround& l : looks) {
      EXPECT_TRUE(l.at_wall) << p.name;
      EXPECT_LT(l.start_ns, l.hold_start_ns);
      EXPECT_LT(l.hold_end_ns, l.end_ns);
      for (int k = 0; k < 3; ++k) {
        const std::int64_t at = l.hold_start_ns + (l.hold_end_ns - l.hold_start_ns) * (2 * k + 1) / 6;
        const Pose pose = t.PoseAt(at);
        const Eigen::Vector3d axis = pose.rotation().col(2);
        // The gaze holds on the target (in plan) ...
        const Eigen::Vector2d to_target = (l.target_w - pose.translation()).head<2>().normalized();
        EXPECT_GT(axis.head<2>().normalized().dot(to_target), std::cos(1e-6)) << p.name;
        // ... and the optical axis meets a wall there first.
        double distance;
        const scenes::Mesh* hit = FirstHit(p.scene, pose.translation(), axis, &distance);
        ++samples;
        // (A wall, something on it, furniture standing against it, or a door's frame or leaf in
        // the wall's face: within the 5 cm an architrave stands out of it.)
        const double wall_distance = (l.target_w - pose.translation()).head<2>().norm() / axis.head<2>().norm();
        on_wall +=
            hit && (hit->label.semantic == SemanticClass::kWall || hit->label.semantic == SemanticClass::kFixture ||
                    (hit->label.semantic == SemanticClass::kFurniture && distance > wall_distance - 0.7) ||
                    (hit->label.semantic == SemanticClass::kDoor && distance > wall_distance - 0.05));
        // How far the look turns from the way ahead (the velocity's direction while walking).
        const Eigen::Vector3d v = t.StateAt(at).velocity_w;
        if (v.head<2>().norm() > 0.05) {
          turned = std::max(
              turned, std::acos(std::clamp(v.head<2>().normalized().dot(axis.head<2>().normalized()), -1.0, 1.0)));
        }
      }
    }
    EXPECT_GE(on_wall, 0.9 * samples) << p.name;
    EXPECT_GT(turned, 0.5) << p.name << ": looks to the side while walking";
  }
  // Without a scene the look-arounds are blind turns to either side.
  const Trajectory blind = Sample();
  for (const LookAround& l : blind.LookArounds()) EXPECT_FALSE(l.at_wall);
}

TEST(Trajectory, IsDeterministic) {
  const PresetScene& p = PresetScenes().back();
  const std::vector<Eigen::Vector3d> points = WalkThroughSpaces(p.scene);
  const Trajectory a = Trajectory::WalkFor(points, WalkOptions{}, 40.0, 250.0, 7, &p.scene);
  const Trajectory b = Trajectory::WalkFor(points, WalkOptions{}, 40.0, 250.0, 7, &p.scene);
  WalkOptions other;
  other.seed = 2;
  const Trajectory c = Trajectory::WalkFor(points, other, 40.0, 250.0, 7, &p.scene);
  ASSERT_EQ(a.end_ns(), b.end_ns());
  bool differs = false;
  for (std::int64_t at = a.start_ns(); at <= a.end_ns(); at += 123456789) {
    const MotionState x = a.StateAt(at), y = b.StateAt(at), z = c.StateAt(at);
    EXPECT_EQ(x.T_w_c.translation(), y.T_w_c.translation());
    EXPECT_EQ(x.T_w_c.rotation(), y.T_w_c.rotation());
    EXPECT_EQ(x.acceleration_w, y.acceleration_w);
    EXPECT_EQ(x.angular_velocity_c, y.angular_velocity_c);
    differs = differs || !(x.T_w_c.rotation() == z.T_w_c.rotation());
  }
  EXPECT_TRUE(differs);  // the walk's seed changes speeds and look-arounds
  EXPECT_NEAR(c.PathLength(), 40.0, 1e-9);
}

// Every sequence of the paper (scenarios/paper/) walks its length in its time at handheld speeds.
TEST(Trajectory, WalksEveryPaperSequence) {
  struct Sequence {
    const char* preset;
    scenes::Stage stage;
    double length, duration;
  };
  using scenes::Stage;
  const Sequence sequences[] = {{"cs1", Stage::kCsEarly, 51, 377},      {"cs2-mid", Stage::kCsMid, 46, 215},
                                {"cs3-furn", Stage::kCsFurn, 30, 180},  {"office1", Stage::kFinished, 90, 670},
                                {"office1", Stage::kFinished, 48, 265}, {"office1", Stage::kFinished, 99, 524},
                                {"office1", Stage::kFinished, 37, 169}, {"office2", Stage::kFinished, 68, 268},
                                {"office2", Stage::kFinished, 73, 370}, {"office2", Stage::kFinished, 41, 172},
                                {"office2", Stage::kFinished, 53, 260}};
  WalkOptions walk;
  walk.peak_turn_rate = 1.5;  // as the paper's scenario files set it
  for (const Sequence& q : sequences) {
    const Building b = LoadBuilding(q.preset, "", "", 1, "test");
    scenes::SceneOptions options;
    options.stage = q.stage;
    const scenes::Scene scene = scenes::BuildScene(b.plan, b.spaces, options);
    const Trajectory t = WalkScene(scene, {}, walk, q.length, q.duration);
    const std::string what = std::string(q.preset) + " " + std::to_string(q.length);
    EXPECT_NEAR(t.PathLength(), q.length, 1e-9) << what;
    EXPECT_NEAR((t.end_ns() - t.start_ns()) * 1e-9, q.duration, 1e-6) << what;
    ExpectHandheldSpeeds(t, what);
    EXPECT_FALSE(t.LookArounds().empty()) << what;
  }
}

}  // namespace
}  // namespace bimslam::sim

namespace bimslam::sim {
namespace {

// A room is looked round, not turned back in: every turn in a room large enough for a round is
// a corner the walk rounds or a turn on the spot of at most ~100 degrees (the sharpest corner a
// blend takes), never the 180 degrees of turning back at the room's centre; the tour is a
// circuit, so that repeating it turns back only where it began.
TEST(WalkThroughSpaces, LooksRoundARoomWithoutTurningBackInIt) {
  const Building b = LoadBuilding("office2", "", "", 1, "test");
  const scenes::Scene scene = scenes::BuildScene(b.plan, b.spaces, {});
  const std::vector<Eigen::Vector3d> points = WalkThroughSpaces(scene);
  EXPECT_LT((points.front() - points.back()).norm(), 1e-9);
  WalkOptions options;
  options.look_amplitude = 0.0;  // the turns of the path alone
  options.gaze_wander_rate = 0.0;
  const Trajectory t = Trajectory::Walk(points, options);
  const auto yaw = [&](std::int64_t at) {
    const Eigen::Vector3d forward = t.PoseAt(at).rotation().col(2);
    return std::atan2(forward.y(), forward.x());
  };
  // Turning back is always a stop (corners sharper than ~100 degrees are not rounded).
  for (const auto& [from, to] : t.Stops()) {
    const Eigen::Vector2d p = t.PoseAt(from).translation().head<2>();
    for (const scenes::Space& s : scene.spaces) {
      if (s.corridor || !s.Contains(p)) continue;
      const double turned = std::abs(std::remainder(yaw(to) - yaw(from), 2.0 * M_PI));
      EXPECT_LT(turned, 1.8) << s.name << " at " << p.transpose();
    }
  }
  // Every room of office2 is entered and walked round; there are rooms to check.
  std::set<std::string> entered;
  for (const Eigen::Vector3d& q : points) {
    for (const scenes::Space& s : scene.spaces) {
      if (!s.corridor && s.Contains(q.head<2>())) entered.insert(s.name);
    }
  }
  EXPECT_EQ(entered.size(), scene.spaces.size() - 1);
  EXPECT_GE(points.size(), 6 * entered.size());  // a round has its way in, four corners and way out
}

}  // namespace
}  // namespace bimslam::sim
