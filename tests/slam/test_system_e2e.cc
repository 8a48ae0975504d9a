// The SLAM core end to end (label e2e, seconds each): a short rendered walk (determinism, ATE,
// threaded mode, blackouts with and without the gyro, dead reckoning, re-anchoring), and the
// shared real recordings through the orb mode.
#include "bimslam/slam/system.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "bimslam/bench/eval.h"
#include "bimslam/bench/peers.h"
#include "bimslam/bench/runner.h"
#include "bimslam/bench/scenario.h"
#include "bimslam/scenes/builder.h"
#include "bimslam/sim/frame_source.h"
#include "bimslam/sim/building.h"
#include "support/test_support.h"

namespace bimslam::slam {
namespace {

using bimslam::testing::SharedData;

// 61 frames (4 s at 15 Hz, 0.5 m walked) of the default scenario: cs1 at the cs-early stage,
// the D435i at 424x240, with its depth noise, colour noise, motion blur and rolling shutter.
struct RenderedWalk {
  CameraModel camera;
  std::vector<sim::SourceFrame> frames;
  StampedTrajectory truth;
  sim::ImuBias imu_bias;  // the turn-on bias its IMU drew
};

// The walk rendered in the scene built with `scene_seed` (the scenario's own by default): the
// same trajectory, and for another seed another as-built state of the same plan (other clutter,
// other surface textures), i.e. views the scenario's map has never seen.
RenderedWalk RenderWalk(std::optional<std::uint64_t> scene_seed = std::nullopt, size_t max_frames = 0) {
  const bench::Scenario s = bench::LoadScenario(bimslam::testing::SourcePath("scenarios/default.yaml"),
                                                {"trajectory.duration_s=4", "trajectory.path_length_m=0.5"});
  const sim::Building building = sim::LoadBuilding(s.preset, s.bim, s.storey, s.seed, s.source);
  scenes::SceneOptions options = s.as_built;
  options.seed = s.seed;
  options.stage = s.stage.value_or(building.stage);
  const scenes::Scene scene = scenes::BuildScene(building.plan, building.spaces, options);
  const sim::Trajectory trajectory = sim::WalkScene(scene, s.waypoints, s.walk, s.path_length_m, s.duration_s);
  options.seed = scene_seed.value_or(s.seed);
  const scenes::Scene rendered = scene_seed ? scenes::BuildScene(building.plan, building.spaces, options) : scene;
  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(2);
  sim::RenderOptions render;
  render.profile = s.sensor;
  const sim::Renderer renderer(rendered, render, device, pool);
  sim::SimulatorSource source(renderer, trajectory, s.seed, max_frames);
  RenderedWalk w;
  w.camera = source.camera();
  w.imu_bias = source.imu_turn_on_bias();
  while (auto f = source.Next()) {
    w.truth.push_back({f->frame.t_ns, *f->T_w_c});
    w.frames.push_back(std::move(*f));
  }
  return w;
}

const RenderedWalk& Walk() {
  static const RenderedWalk walk = RenderWalk();
  return walk;
}

Result TrackAll(const SystemOptions& options, const std::vector<sim::SourceFrame>& frames, const CameraModel& camera,
                std::vector<FrameReport>* reports = nullptr) {
  System system(options, camera);
  for (const sim::SourceFrame& f : frames) {
    const FrameReport r = system.Track(f.frame);
    if (reports) reports->push_back(r);
  }
  return system.Finish();
}

// The walk with frames [from, to) black: no colour, no depth (a hand over the lens).
std::vector<sim::SourceFrame> WithBlackout(const RenderedWalk& w, size_t from, size_t to) {
  std::vector<sim::SourceFrame> frames = w.frames;
  for (size_t i = from; i < to; ++i) {
    frames[i].frame.colour = Image<Rgb8>(w.camera.width, w.camera.height);
    frames[i].frame.depth = Image<float>(w.camera.width, w.camera.height, std::numeric_limits<float>::quiet_NaN());
  }
  return frames;
}

// The walk with the colour of frames [from, to) flat grey (no keypoints: a bare wall, a dark
// corner), the depth as rendered.
std::vector<sim::SourceFrame> WithFlatColour(const RenderedWalk& w, size_t from, size_t to) {
  std::vector<sim::SourceFrame> frames = w.frames;
  for (size_t i = from; i < to; ++i) {
    Image<Rgb8>& c = frames[i].frame.colour;
    for (int v = 0; v < c.height(); ++v) {
      for (int u = 0; u < c.width(); ++u) c(u, v) = Rgb8{120, 120, 120};
    }
  }
  return frames;
}

// The walk with frames [from, to) (before frame 40) seen through another as-built state of the
// building: other clutter and textures, a part the map does not cover. Its colour and labels,
// and with depth_too its depth (else the depth is the walk's own, as the odometry needs it).
std::vector<sim::SourceFrame> WithAnotherAsBuiltState(const RenderedWalk& w, size_t from, size_t to, bool depth_too) {
  static const RenderedWalk other = RenderWalk(w.frames.size() + 1000, 40);
  std::vector<sim::SourceFrame> frames = w.frames;
  for (size_t i = from; i < to; ++i) {
    frames[i].frame.colour = other.frames[i].frame.colour;
    frames[i].frame.labels = other.frames[i].frame.labels;
    if (depth_too) frames[i].frame.depth = other.frames[i].frame.depth;
  }
  return frames;
}

StampedTrajectory Tracked(const Result& result) {
  StampedTrajectory out;
  for (const FramePose& f : result.frames) {
    if (IsTracked(f.status)) out.push_back({f.t_ns, f.T_w_c});
  }
  return out;
}

// The tests of tracking after the start count frames from the first: their map starts there,
// upright, as without an IMU (the accelerometer's wait and up are tested on their own below).
SystemOptions FromTheFirstFrame() {
  SystemOptions options;
  options.gravity.from_accelerometer = false;
  return options;
}

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// The bound on a rendered walk's ATE. The D435i at 424x240 (f = 212 px, b = 50 mm, disparity
// noise 0.08 px) measures a point at 2.5 m with RMS(z) = z^2 0.08 / (f b) ~ 4.7 cm. A pose
// from >= 100 such points is good to ~5 mm; chained over the ~6 keyframes of this walk as a
// random walk, ~1.2 cm. Three times that covers the remaining effects (rolling shutter, blur,
// colour-depth registration), so 4 cm: a working tracker stays within it, a broken one (wrong
// scale, a lost frame re-anchored) is decimetres off.
constexpr double kRenderedAteBound = 0.04;

// Twice in one process, so the second run's heap is laid out unlike the first's: nothing may
// depend on where blocks land (the walls mode's solver once did, in the last bits).
TEST(SystemE2e, DeterministicModeIsBitIdentical) {
  const RenderedWalk& w = Walk();
  ASSERT_GE(w.frames.size(), 60u);
  for (const bool walls : {false, true}) {
    SCOPED_TRACE(walls ? "walls mode" : "orb mode");
    SystemOptions options;
    options.walls.enabled = walls;
    const Result a = TrackAll(options, w.frames, w.camera);
    std::vector<std::unique_ptr<double[]>> shuffle;  // blocks left live between the runs
    for (int i = 0; i < 64; ++i) shuffle.emplace_back(new double[7 + 4 * (i % 5)]);
    const Result b = TrackAll(options, w.frames, w.camera);
    ASSERT_EQ(a.frames.size(), b.frames.size());
    for (size_t i = 0; i < a.frames.size(); ++i) {
      EXPECT_EQ(a.frames[i].status, b.frames[i].status) << i;
      EXPECT_EQ(a.frames[i].T_w_c.quaternion().coeffs(), b.frames[i].T_w_c.quaternion().coeffs()) << i;
      EXPECT_EQ(a.frames[i].T_w_c.translation(), b.frames[i].T_w_c.translation()) << i;
    }
    ASSERT_EQ(a.keyframes.size(), b.keyframes.size());
    for (size_t i = 0; i < a.keyframes.size(); ++i) {
      EXPECT_EQ(a.keyframes[i].t_ns, b.keyframes[i].t_ns);
      EXPECT_EQ(a.keyframes[i].T_w_c.translation(), b.keyframes[i].T_w_c.translation());
    }
    ASSERT_EQ(a.map_points_w.size(), b.map_points_w.size());
    for (size_t i = 0; i < a.map_points_w.size(); ++i) EXPECT_EQ(a.map_points_w[i], b.map_points_w[i]) << i;
    EXPECT_EQ(a.maps, b.maps);
    ASSERT_EQ(a.walls.size(), b.walls.size());
    for (size_t i = 0; i < a.walls.size(); ++i) {
      EXPECT_EQ(a.walls[i].plane_w.normal(), b.walls[i].plane_w.normal()) << i;
      EXPECT_EQ(a.walls[i].plane_w.d(), b.walls[i].plane_w.d()) << i;
    }
    if (walls) {
      EXPECT_FALSE(a.walls.empty());  // the walls mode had walls to get wrong
    }
  }
}

TEST(SystemE2e, TracksARenderedWalk) {
  const RenderedWalk& w = Walk();
  std::vector<FrameReport> reports;
  const Result r = TrackAll(FromTheFirstFrame(), w.frames, w.camera, &reports);
  ASSERT_EQ(r.frames.size(), w.frames.size());
  EXPECT_EQ(reports.front().status, TrackStatus::kInitialised);
  for (size_t i = 1; i < reports.size(); ++i) EXPECT_EQ(reports[i].status, TrackStatus::kTracked) << "frame " << i;
  EXPECT_EQ(r.maps, 1);
  EXPECT_GE(r.keyframes.size(), 2u);
  EXPECT_GT(r.timings.local_ba_calls, 0);
  const StampedTrajectory estimate = Tracked(r);
  EXPECT_EQ(bench::TrackedFraction(estimate.size(), w.frames.size()), 1.0);
  // The first frame is the map's origin: align it as the harness does (SE(3) Umeyama).
  const double ate = bench::ComputeAte(w.truth, estimate).stats.rmse;
  EXPECT_LT(ate, kRenderedAteBound);
  std::printf("rendered walk: %zu frames, %zu keyframes, ATE %.1f mm\n", w.frames.size(), r.keyframes.size(),
              1000 * ate);
}

// The simulated D435i's accelerometer (BMI055 noise and a turn-on bias of 70 mg per axis, one
// sigma) gives the map's up: the first second waits, then the map starts with the mean
// specific force as up, within 3 sigma of the bias's tilt, 3.03 x 70 mg / g ~ 12 deg at 99 %
// for the two horizontal axes together, and within what this run's bias tilts it by (|b| / g)
// plus the gyro's bias turning the older samples (|b_gyro| x 1 s). In the walls mode the floor
// in view refines it to the depth's precision: at 424x240 the normal of the floor's cells
// (sigma_z = 0.0075 z^2 at 1.5-4 m) is good to about half a degree; 1 deg.
TEST(SystemE2e, TheMapsUpComesFromTheAccelerometerAndTheFloor) {
  const RenderedWalk& w = Walk();
  for (const bool walls : {false, true}) {
    SCOPED_TRACE(walls ? "walls mode" : "orb mode");
    SystemOptions options;
    options.walls.enabled = walls;
    std::vector<FrameReport> reports;
    const Result r = TrackAll(options, w.frames, w.camera, &reports);
    EXPECT_EQ(r.gravity, walls ? UpSource::kAccelerometerAndLevelSurfaces : UpSource::kAccelerometer);
    size_t first = 0;
    while (first < reports.size() && reports[first].status == TrackStatus::kNotInitialised) ++first;
    ASSERT_LT(first, reports.size());
    // At 15 Hz the frames of the first second (their samples reach 1 s only at frame 15).
    EXPECT_EQ(first, 15u);
    EXPECT_EQ(reports[first].status, TrackStatus::kInitialised);
    const Eigen::Vector3d up = reports[first].T_w_c.rotation().transpose() * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d truth = w.truth[first].T_w_c.rotation().transpose() * Eigen::Vector3d::UnitZ();
    const double error = AngleBetween(up, truth);
    std::printf("%s: up %.2f deg off (turn-on bias %.0f mg, %.2f deg/s)\n", walls ? "walls" : "orb", error * 180 / M_PI,
                1000 * w.imu_bias.accel.norm() / 9.80665, w.imu_bias.gyro.norm() * 180 / M_PI);
    if (walls) {
      EXPECT_LT(error, 1.0 * M_PI / 180.0);
    } else {
      EXPECT_LT(error, 3.03 * 0.070);
      EXPECT_LT(error, w.imu_bias.accel.norm() / 9.80665 + w.imu_bias.gyro.norm() * 1.0);
    }
    EXPECT_LT(bench::ComputeAte(w.truth, Tracked(r)).stats.rmse, kRenderedAteBound);
  }
}

TEST(SystemE2e, ThreadedModeTracks) {
  const RenderedWalk& w = Walk();
  SystemOptions options = FromTheFirstFrame();
  options.threaded = true;
  const Result r = TrackAll(options, w.frames, w.camera);
  const StampedTrajectory estimate = Tracked(r);
  EXPECT_EQ(bench::TrackedFraction(estimate.size(), w.frames.size()), 1.0);
  EXPECT_LT(bench::ComputeAte(w.truth, estimate).stats.rmse, kRenderedAteBound);
  EXPECT_GT(r.timings.local_ba_calls, 0);
}

TEST(SystemE2e, ABlackoutIsLostThenRecoveredNeverACrash) {
  const RenderedWalk& w = Walk();
  // Frames 25-39 black (a hand over the lens): longer than relocalisation is given.
  const std::vector<sim::SourceFrame> frames = WithBlackout(w, 25, 40);
  for (bool threaded : {false, true}) {
    SystemOptions options = FromTheFirstFrame();
    options.threaded = threaded;
    options.tracker.imu.enabled = false;  // the camera alone (see the next test for the gyro)
    std::vector<FrameReport> reports;
    const Result r = TrackAll(options, frames, w.camera, &reports);
    for (size_t i = 0; i < 25; ++i) EXPECT_TRUE(IsTracked(reports[i].status)) << i;
    for (size_t i = 25; i < 40; ++i) {
      EXPECT_EQ(reports[i].status, TrackStatus::kLost) << "frame " << i << " is " << ToString(reports[i].status);
      // While lost the estimate stays at the last good pose, as the mapper still refines the
      // map under it (the tracker follows its reference keyframe): by no more than the
      // tracking error the local BA corrects.
      const Pose step = reports[24].T_w_c.Inverse() * reports[i].T_w_c;
      EXPECT_LT(step.translation().norm(), kRenderedAteBound) << i;
      EXPECT_LT(Eigen::AngleAxisd(step.quaternion()).angle(), 1.0 * M_PI / 180.0) << i;
    }
    EXPECT_TRUE(reports[40].status == TrackStatus::kRelocalised || reports[40].status == TrackStatus::kNewMap)
        << ToString(reports[40].status);
    for (size_t i = 41; i < reports.size(); ++i) EXPECT_TRUE(IsTracked(reports[i].status)) << i;
    EXPECT_EQ(r.frames.size(), frames.size());
    EXPECT_GE(r.maps, 1);
    // Each frame and keyframe says which map it was in at the end: the first before the
    // blackout, the last after it (the first again if relocalised); the last for all when the
    // new map recognised the first and merged it (LoopOptions::merge_maps).
    EXPECT_EQ(r.maps_at_end, r.maps - static_cast<int>(r.loops.merges.size()));
    const int first = r.loops.merges.empty() ? 0 : r.maps - 1;
    for (size_t i = 0; i < 25; ++i) EXPECT_EQ(r.frames[i].map, first) << i;
    for (size_t i = 40; i < r.frames.size(); ++i) EXPECT_EQ(r.frames[i].map, r.maps - 1) << i;
    EXPECT_EQ(r.keyframes.front().map, first);
    EXPECT_EQ(r.keyframes.back().map, r.maps - 1);
    EXPECT_EQ(r.wall_maps.size(), r.walls.size());
  }
}

TEST(SystemE2e, TheGyroCarriesABlackoutInTheSameMap) {
  const RenderedWalk& w = Walk();
  ASSERT_FALSE(w.frames[30].frame.imu.empty()) << "the simulated D435i delivers its IMU samples";
  // The same 1 s blackout, the IMU still measuring: the pose is carried on by the gyro's
  // rotation and the last velocity, the map is searched around it, and the camera is found
  // again in the same map instead of starting a new one.
  const std::vector<sim::SourceFrame> frames = WithBlackout(w, 25, 40);
  std::vector<FrameReport> reports;
  const Result r = TrackAll(FromTheFirstFrame(), frames, w.camera, &reports);
  for (size_t i = 25; i < 40; ++i)
    EXPECT_EQ(reports[i].status, TrackStatus::kLost) << i << " " << ToString(reports[i].status);
  EXPECT_EQ(reports[40].status, TrackStatus::kRelocalised) << ToString(reports[40].status);
  for (size_t i = 41; i < reports.size(); ++i) EXPECT_TRUE(IsTracked(reports[i].status)) << i;
  EXPECT_EQ(r.maps, 1);
  // Back in the same map, the walk is as accurate as without the gap.
  EXPECT_LT(bench::ComputeAte(w.truth, Tracked(r)).stats.rmse, kRenderedAteBound);
  // The last lost frame, against the truth relative to the last tracked one: the gyro's rotation
  // is good to its noise (0.014 deg/s/sqrt(Hz): ~0.01 deg in 1 s) plus the tracked start's
  // ~0.1 deg, plus what its turn-on bias (BMI055: ~1 deg/s) turns in the gap's 1 s, less what
  // the online estimate has learnt of it in the 1.6 s tracked before; the velocity extrapolated is nearer than the pose held (this walk speeds up
  // during the gap, so not by much, but it must not be farther).
  const Pose truth_step = w.truth[24].T_w_c.Inverse() * w.truth[39].T_w_c;
  const Pose step = reports[24].T_w_c.Inverse() * reports[39].T_w_c;
  std::printf("blackout: truth turned %.2f deg and moved %.1f mm; propagated %.2f deg, %.1f mm\n",
              Eigen::AngleAxisd(truth_step.quaternion()).angle() * 180 / M_PI, 1000 * truth_step.translation().norm(),
              Eigen::AngleAxisd(step.quaternion()).angle() * 180 / M_PI, 1000 * step.translation().norm());
  const double gap_s = (w.truth[39].t_ns - w.truth[24].t_ns) * 1e-9;
  EXPECT_LT(Eigen::AngleAxisd((truth_step.Inverse() * step).quaternion()).angle(),
            0.3 * M_PI / 180 + w.imu_bias.gyro.norm() * gap_s);
  EXPECT_LT((truth_step.translation() - step.translation()).norm(), truth_step.translation().norm());
}

TEST(SystemE2e, ANewMapAfterAGyroCarriedLossKnowsHowFarItsStartMayBeOff) {
  const RenderedWalk& w = Walk();
  // The 1 s blackout, the gyro searching the map for only half of it: a new map starts where the
  // gyro carried the camera, at the first frame with features again (40).
  const std::vector<sim::SourceFrame> frames = WithBlackout(w, 25, 40);
  SystemOptions options = FromTheFirstFrame();
  options.tracker.imu.max_lost_s = 0.5;
  std::vector<FrameReport> reports;
  const Result r = TrackAll(options, frames, w.camera, &reports);
  ASSERT_EQ(reports[40].status, TrackStatus::kNewMap) << ToString(reports[40].status);
  ASSERT_EQ(r.maps, 2);
  ASSERT_EQ(r.map_reach_m.size(), 2u);
  EXPECT_EQ(r.map_reach_m[0], 0.0);
  // Where the new map started against where the camera truly went since the last tracked frame:
  // the propagation's error is within the reach. The reach is the propagation's bound over the
  // 1 s gap (a walker's change of speed, 0.5 m/s, over it) plus the relocalisation's 0.3 m:
  // counted from the last pose, not from the new keyframe that just became one.
  const Pose truth_step = w.truth[24].T_w_c.Inverse() * w.truth[40].T_w_c;
  const Pose step = reports[24].T_w_c.Inverse() * reports[40].T_w_c;
  const double error = (truth_step.translation() - step.translation()).norm();
  std::printf("new map after 1 s: start %.1f mm off, reach %.2f m\n", 1000 * error, r.map_reach_m[1]);
  EXPECT_LT(error, r.map_reach_m[1]);
  const double gap_s = (frames[40].frame.t_ns - frames[24].frame.t_ns) * 1e-9;
  EXPECT_NEAR(r.map_reach_m[1], 0.3 + 0.5 * gap_s, 1e-9);
  // Without the gyro the new map's frame is turned by whatever the camera turned: no bound.
  options.tracker.imu.enabled = false;
  const Result blind = TrackAll(options, frames, w.camera);
  ASSERT_EQ(blind.maps, 2);
  EXPECT_FALSE(std::isfinite(blind.map_reach_m[1]));
}

TEST(SystemE2e, WhereTheMapIsNotFoundTheGyroReanchorsInTheSameMap) {
  const RenderedWalk& w = Walk();
  // Frames 25-39 show the same walk through another as-built state of the building (other
  // clutter and textures: a part the map does not cover), with the dead reckoning off. The
  // features find nothing of the map, so after dead_reckoning.frames_before_keyframe lost
  // frames a keyframe starts at the gyro-propagated pose in the same map (no new map), and the
  // camera tracks on from there.
  const std::vector<sim::SourceFrame> frames = WithAnotherAsBuiltState(w, 25, 40, /*depth_too=*/true);
  SystemOptions options = FromTheFirstFrame();
  options.tracker.dead_reckoning.enabled = false;
  std::vector<FrameReport> reports;
  const Result r = TrackAll(options, frames, w.camera, &reports);
  int reanchored = 0;
  for (size_t i = 25; i < 40; ++i) reanchored += reports[i].status == TrackStatus::kReanchored ? 1 : 0;
  EXPECT_GE(reanchored, 1);
  EXPECT_EQ(r.maps, 1);
  for (size_t i = 41; i < reports.size(); ++i)
    EXPECT_TRUE(IsTracked(reports[i].status)) << i << " " << ToString(reports[i].status);
  // The link across the gap is the gyro's rotation and the extrapolated velocity: over the
  // first lost frames (1/3 s at up to ~0.3 m/s^2 of acceleration) it adds ~2 cm to the frames
  // after it, and the RMS over the walk stays within the walk's bound.
  const double ate = bench::ComputeAte(w.truth, Tracked(r)).stats.rmse;
  EXPECT_LT(ate, kRenderedAteBound);
  std::string statuses;
  for (size_t i = 24; i < 42; ++i) statuses += std::string(" ") + ToString(reports[i].status);
  std::printf("reanchored walk: ATE %.1f mm; frames 24-41:%s\n", 1000 * ate, statuses.c_str());
  // Without the gyro the same frames start a new map.
  options.tracker.imu.enabled = false;
  EXPECT_GE(TrackAll(options, frames, w.camera).maps, 2);
}

TEST(SystemE2e, AfterDeadReckoningAKeyframeStartsAtThePredictedPose) {
  const RenderedWalk& w = Walk();
  // Frames 25-39 show the same walk through another as-built state (other clutter and
  // textures), without the gyro: the features find too little of the map, the depth carries the
  // pose, and after dead_reckoning.frames_before_keyframe such frames a keyframe starts in the
  // same map. It starts where the odometry predicts, one walking step from the frame before;
  // not where the failed search of the map left the pose (a pose fitted to a few wrong matches).
  const std::vector<sim::SourceFrame> frames = WithAnotherAsBuiltState(w, 25, 40, /*depth_too=*/false);
  SystemOptions options = FromTheFirstFrame();
  options.tracker.imu.enabled = false;
  std::vector<FrameReport> reports;
  TrackAll(options, frames, w.camera, &reports);
  int reanchored = 0;
  for (size_t i = 26; i < 40; ++i) {
    if (reports[i].status != TrackStatus::kReanchored || reports[i - 1].status != TrackStatus::kDeadReckoned) continue;
    ++reanchored;
    // One frame's step at the walk's speed, as the odometry measured the last one: the truth's
    // step from the frame before plus the odometry's error, a few millimetres per step (see the
    // next test), well within 1 cm.
    const Pose truth_step = w.truth[i - 1].T_w_c.Inverse() * w.truth[i].T_w_c;
    const Pose step = reports[i - 1].T_w_c.Inverse() * reports[i].T_w_c;
    const double off = (step.translation() - truth_step.translation()).norm();
    std::printf("reanchored at frame %zu: its step off the truth's by %.1f mm\n", i, 1000 * off);
    EXPECT_LT(off, 0.01) << i;
    EXPECT_LT(Eigen::AngleAxisd((truth_step.Inverse() * step).quaternion()).angle(), 1.0 * M_PI / 180) << i;
  }
  EXPECT_GE(reanchored, 1);
}

TEST(SystemE2e, FeaturelessFramesAreDeadReckonedOnTheDepth) {
  const RenderedWalk& w = Walk();
  // Twelve frames whose colour is flat grey (no keypoints: a bare wall, a dark corner) while the
  // depth still sees the room: the pose carries on by RGB-D odometry, and the features find the
  // same map again afterwards.
  std::vector<sim::SourceFrame> frames = WithFlatColour(w, 30, 42);
  std::vector<FrameReport> reports;
  const Result r = TrackAll(FromTheFirstFrame(), frames, w.camera, &reports);
  for (size_t i = 30; i < 42; ++i)
    EXPECT_EQ(reports[i].status, TrackStatus::kDeadReckoned) << i << " " << ToString(reports[i].status);
  for (size_t i = 42; i < reports.size(); ++i)
    EXPECT_TRUE(IsTracked(reports[i].status)) << i << " " << ToString(reports[i].status);
  EXPECT_EQ(r.maps, 1);
  StampedTrajectory with_pose;
  for (const FramePose& f : r.frames) {
    if (HasPose(f.status)) with_pose.push_back({f.t_ns, f.T_w_c});
  }
  EXPECT_EQ(with_pose.size(), frames.size());
  // Twelve odometry steps add a few millimetres each at most (the corner test bounds one step
  // on exact depth to 2 mm; the sensor's noise averages over ~25k pixels): within the walk's bound.
  EXPECT_LT(bench::ComputeAte(w.truth, with_pose).stats.rmse, kRenderedAteBound);
  // Without dead reckoning the same frames are lost.
  SystemOptions off = FromTheFirstFrame();
  off.tracker.dead_reckoning.enabled = false;
  std::vector<FrameReport> lost;
  TrackAll(off, frames, w.camera, &lost);
  EXPECT_EQ(lost[35].status, TrackStatus::kLost) << ToString(lost[35].status);
}

TEST(SystemE2e, ADeadReckoningStepTheGyroAndVelocityDenyIsRefused) {
  const RenderedWalk& w = Walk();
  // The featureless stretch above, one frame of it with its depth read 4 % long (a range jump,
  // as a depth glitch gives): the ICP follows it with a ~0.1 m step forward, within what it
  // takes for a handheld move between frames (max_step_m) but far beyond what the velocity can
  // change in 1/15 s. With the gyro and the velocity the step is refused and the frame is lost;
  // without them it is dead-reckoned.
  std::vector<sim::SourceFrame> frames = WithFlatColour(w, 30, 42);
  Image<float>& depth = frames[34].frame.depth;
  for (int v = 0; v < depth.height(); ++v) {
    for (int u = 0; u < depth.width(); ++u) depth(u, v) *= 1.04f;
  }
  std::vector<FrameReport> with_gyro, without;
  TrackAll(FromTheFirstFrame(), frames, w.camera, &with_gyro);
  SystemOptions off = FromTheFirstFrame();
  off.tracker.imu.enabled = false;
  TrackAll(off, frames, w.camera, &without);
  EXPECT_EQ(with_gyro[33].status, TrackStatus::kDeadReckoned) << ToString(with_gyro[33].status);
  EXPECT_EQ(with_gyro[34].status, TrackStatus::kLost) << ToString(with_gyro[34].status);
  EXPECT_EQ(without[34].status, TrackStatus::kDeadReckoned) << ToString(without[34].status);
}

TEST(SystemE2e, AShortBlackoutIsLostThenRelocalised) {
  const RenderedWalk& w = Walk();
  // Three black frames: shorter than lost_frames_before_new_map, so the map is kept and the
  // camera is found in it again.
  const std::vector<sim::SourceFrame> frames = WithBlackout(w, 30, 33);
  std::vector<FrameReport> reports;
  const Result r = TrackAll(FromTheFirstFrame(), frames, w.camera, &reports);
  for (size_t i = 30; i < 33; ++i) EXPECT_EQ(reports[i].status, TrackStatus::kLost) << ToString(reports[i].status);
  EXPECT_EQ(reports[33].status, TrackStatus::kRelocalised) << ToString(reports[33].status);
  for (size_t i = 34; i < reports.size(); ++i) EXPECT_EQ(reports[i].status, TrackStatus::kTracked) << i;
  EXPECT_EQ(r.maps, 1);
  // Back in the same map, the walk is as accurate as without the gap.
  EXPECT_LT(bench::ComputeAte(w.truth, Tracked(r)).stats.rmse, kRenderedAteBound);
}

// The shared real recordings through the orb mode as `bimslam replay` runs it.
bench::RunResult Replay(sim::FrameSource& source) {
  auto peer = bench::MakePeer("orb", source.camera());
  const bench::PeerRun run = bench::RunPeer(source, *peer);
  bench::RunResult result;
  EXPECT_TRUE(bench::Score(run, &result));
  return result;
}

TEST(SystemE2e, IclOfficeBeatsOpen3dsBound) {
  const std::string folder = SharedData("rgbd/icl_office_kt3_100");
  BIMSLAM_REQUIRE_SHARED(folder);
  sim::IclSource source(folder);
  const bench::RunResult r = Replay(source);
  EXPECT_EQ(r.tracked_fraction, 1.0);
  ASSERT_TRUE(r.ate_rmse_m);
  // The bar: below Open3D's 25 mm (bench/RESULTS.md has it at 15.7 mm on this subset).
  EXPECT_LT(*r.ate_rmse_m, 0.025);
  std::printf("icl_office_kt3_100: ATE %.1f mm\n", 1000 * *r.ate_rmse_m);
}

TEST(SystemE2e, TumDeskTracksEveryFrame) {
  const std::string folder = SharedData("rgbd/tum_fr2_desk_50");
  BIMSLAM_REQUIRE_SHARED(folder);
  sim::TumSource source(folder, sim::CameraPreset("tum-fr2"), sim::CameraPresetDepthFactor("tum-fr2"));
  const bench::RunResult r = Replay(source);
  EXPECT_EQ(r.tracked_fraction, 1.0);
  ASSERT_TRUE(r.ate_rmse_m);
  // The bar: below the peers' 7 mm. The Kinect's depth noise on the desk at 1-2 m is
  // 1.5-6 mm per point (~1.5e-3 z^2) averaged over hundreds of points per frame, and the
  // motion-capture truth is good to ~1 mm, so a tracker reading fr2's depth at its calibrated
  // scale is a few millimetres off; one that is not (wrong depth factor, drifting map) is not.
  EXPECT_LT(*r.ate_rmse_m, 0.007);
  std::printf("tum_fr2_desk_50: ATE %.1f mm\n", 1000 * *r.ate_rmse_m);
}

}  // namespace
}  // namespace bimslam::slam
