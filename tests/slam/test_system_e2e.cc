// The SLAM core end to end (label e2e, seconds each): a short rendered walk (determinism, ATE,
// threaded mode, a blackout), and the shared real recordings through the orb mode.
#include "bimslam/slam/system.h"

#include <gtest/gtest.h>

#include "bimslam/bench/eval.h"
#include "bimslam/bench/peers.h"
#include "bimslam/bench/runner.h"
#include "bimslam/bench/scenario.h"
#include "bimslam/scenes/builder.h"
#include "bimslam/sim/frame_source.h"
#include "bimslam/sim/sim_scenario.h"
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
};

const RenderedWalk& Walk() {
  static const RenderedWalk walk = [] {
    const bench::Scenario s = bench::LoadScenario(bimslam::testing::SourcePath("scenarios/default.yaml"),
                                                  {"trajectory.duration_s=4", "trajectory.path_length_m=0.5"});
    const sim::Building building = sim::LoadBuilding(s.preset, s.bim, s.storey, s.seed, s.source);
    scenes::SceneOptions options = s.as_built;
    options.seed = s.seed;
    options.stage = s.stage.value_or(building.stage);
    const scenes::Scene scene = scenes::BuildScene(building.plan, building.spaces, options);
    const sim::Trajectory trajectory = sim::WalkScene(scene, s.waypoints, s.walk, s.path_length_m, s.duration_s);
    const sim::EmbreeDevice device;
    const sim::WorkerPool pool(2);
    sim::RenderOptions render;
    render.profile = s.sensor;
    const sim::Renderer renderer(scene, render, device, pool);
    sim::SimulatorSource source(renderer, trajectory, s.seed);
    RenderedWalk w;
    w.camera = source.camera();
    while (auto f = source.Next()) {
      w.truth.push_back({f->frame.t_ns, *f->T_w_c});
      w.frames.push_back(std::move(*f));
    }
    return w;
  }();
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

StampedTrajectory Tracked(const Result& result) {
  StampedTrajectory out;
  for (const FramePose& f : result.frames) {
    if (IsTracked(f.status)) out.push_back({f.t_ns, f.T_w_c});
  }
  return out;
}

// The bound on a rendered walk's ATE. The D435i at 424x240 (f = 212 px, b = 50 mm, disparity
// noise 0.08 px) measures a point at 2.5 m with RMS(z) = z^2 0.08 / (f b) ~ 4.7 cm. A pose
// from >= 100 such points is good to ~5 mm; chained over the ~6 keyframes of this walk as a
// random walk, ~1.2 cm. Three times that covers the remaining effects (rolling shutter, blur,
// colour-depth registration), so 4 cm: a working tracker stays within it, a broken one (wrong
// scale, a lost frame re-anchored) is decimetres off.
constexpr double kRenderedAteBound = 0.04;

TEST(SystemE2e, DeterministicModeIsBitIdentical) {
  const RenderedWalk& w = Walk();
  ASSERT_GE(w.frames.size(), 60u);
  const Result a = TrackAll(SystemOptions{}, w.frames, w.camera), b = TrackAll(SystemOptions{}, w.frames, w.camera);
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
}

TEST(SystemE2e, TracksARenderedWalk) {
  const RenderedWalk& w = Walk();
  std::vector<FrameReport> reports;
  const Result r = TrackAll(SystemOptions{}, w.frames, w.camera, &reports);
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
  std::printf("rendered walk: %zu frames, %zu keyframes, ATE %.1f mm\n", w.frames.size(), r.keyframes.size(), 1000 * ate);
}

TEST(SystemE2e, ThreadedModeTracks) {
  const RenderedWalk& w = Walk();
  SystemOptions options;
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
    SystemOptions options;
    options.threaded = threaded;
    std::vector<FrameReport> reports;
    const Result r = TrackAll(options, frames, w.camera, &reports);
    for (size_t i = 0; i < 25; ++i) EXPECT_TRUE(IsTracked(reports[i].status)) << i;
    for (size_t i = 25; i < 40; ++i) {
      EXPECT_EQ(reports[i].status, TrackStatus::kLost) << "frame " << i << " is " << ToString(reports[i].status);
      // While lost the estimate stays at the last good pose.
      EXPECT_TRUE(reports[i].T_w_c.IsApprox(reports[24].T_w_c, 1e-12, 1e-12)) << i;
    }
    EXPECT_TRUE(reports[40].status == TrackStatus::kRelocalised || reports[40].status == TrackStatus::kNewMap)
        << ToString(reports[40].status);
    for (size_t i = 41; i < reports.size(); ++i) EXPECT_TRUE(IsTracked(reports[i].status)) << i;
    EXPECT_EQ(r.frames.size(), frames.size());
    EXPECT_GE(r.maps, 1);
  }
}

TEST(SystemE2e, FeaturelessFramesAreDeadReckonedOnTheDepth) {
  const RenderedWalk& w = Walk();
  // Twelve frames whose colour is flat grey (no keypoints: a bare wall, a dark corner) while the
  // depth still sees the room: the pose carries on by RGB-D odometry, and the features find the
  // same map again afterwards.
  std::vector<sim::SourceFrame> frames = w.frames;
  for (size_t i = 30; i < 42; ++i) {
    Image<Rgb8>& c = frames[i].frame.colour;
    for (int v = 0; v < c.height(); ++v) {
      for (int u = 0; u < c.width(); ++u) c(u, v) = Rgb8{120, 120, 120};
    }
  }
  std::vector<FrameReport> reports;
  const Result r = TrackAll(SystemOptions{}, frames, w.camera, &reports);
  for (size_t i = 30; i < 42; ++i) EXPECT_EQ(reports[i].status, TrackStatus::kDeadReckoned) << i << " " << ToString(reports[i].status);
  for (size_t i = 42; i < reports.size(); ++i) EXPECT_TRUE(IsTracked(reports[i].status)) << i << " " << ToString(reports[i].status);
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
  SystemOptions off;
  off.tracker.dead_reckoning.enabled = false;
  std::vector<FrameReport> lost;
  TrackAll(off, frames, w.camera, &lost);
  EXPECT_EQ(lost[35].status, TrackStatus::kLost) << ToString(lost[35].status);
}

TEST(SystemE2e, AShortBlackoutIsLostThenRelocalised) {
  const RenderedWalk& w = Walk();
  // Three black frames: shorter than lost_frames_before_new_map, so the map is kept and the
  // camera is found in it again.
  const std::vector<sim::SourceFrame> frames = WithBlackout(w, 30, 33);
  std::vector<FrameReport> reports;
  const Result r = TrackAll(SystemOptions{}, frames, w.camera, &reports);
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
