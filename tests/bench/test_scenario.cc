#include "bimslam/bench/scenario.h"

#include <gtest/gtest.h>

#include <cmath>

#include "bimslam/bench/setup.h"

#include "bimslam/core/input_error.h"
#include "support/test_support.h"

namespace bimslam::bench {
namespace {

void ExpectError(const std::string& text, int line, const std::string& key, const std::string& words,
                 const std::vector<std::string>& overrides = {}) {
  bimslam::testing::ExpectInputError([&] { ParseScenario(text, "s.yaml", overrides); }, "s.yaml", line, key, words,
                                     text);
}

TEST(Scenario, ReadsEveryField) {
  const Scenario s = ParseScenario(R"(
name: test
building: {preset: cs2-mid}
stage: cs-mid
seed: 7
as_built:
  tolerance_offset_m: 0.02
  tolerance_angle_deg: 0.5
  deviations: [{id: W03, offset_m: 0.1, angle_deg: 2}]
  not_built: [W05]
  partial_fraction: 0.2
trajectory:
  path_length_m: 20
  duration_s: 100
  walk: {peak_speed: 0.5, pause_s: 3, corner_cut_m: 0.5, seed: 9}
  timing: {jitter_sigma_s: 0.0005}
sensor: {base: d435i-640, depth: {rate_hz: 15}}
render: {motion_blur_samples: 3}
prior: {omit: 0.25, deviate: moderate, seed: 3}
init_walls: [W01, W04]
slam: {mode: open3d-odometry}
runs: 3
)",
                                   "s.yaml");
  EXPECT_EQ(s.name, "test");
  EXPECT_EQ(s.preset, "cs2-mid");
  EXPECT_EQ(*s.stage, scenes::Stage::kCsMid);
  EXPECT_EQ(s.seed, 7u);
  EXPECT_EQ(s.as_built.tolerance_offset_m, 0.02);
  EXPECT_NEAR(s.as_built.tolerance_angle_rad, 0.5 * M_PI / 180, 1e-15);
  ASSERT_EQ(s.as_built.deviations.size(), 1u);
  EXPECT_NEAR(s.as_built.deviations[0].angle_rad, 2 * M_PI / 180, 1e-15);
  EXPECT_EQ(s.as_built.not_built, std::vector<std::string>{"W05"});
  EXPECT_EQ(s.as_built.partial_fraction, 0.2);
  EXPECT_EQ(s.path_length_m, 20);
  EXPECT_EQ(s.walk.peak_speed, 0.5);
  EXPECT_EQ(s.walk.pause_s, 3.0);
  EXPECT_EQ(s.walk.corner_cut_m, 0.5);
  EXPECT_EQ(s.walk.seed, 9u);
  EXPECT_EQ(s.motion_blur_samples, 3);
  EXPECT_EQ(s.timing.jitter_sigma_s, 0.0005);
  EXPECT_EQ(s.sensor.depth.rate_hz, 15);
  EXPECT_EQ(s.prior_omit, 0.25);
  EXPECT_EQ(s.prior_deviation.max_offset_m, bim::kModerateDeviation.max_offset_m);
  EXPECT_EQ(s.init_walls.size(), 2u);
  EXPECT_EQ(s.mode, "open3d-odometry");
  EXPECT_EQ(s.runs, 3);
}

TEST(Scenario, SetOverridesAnyField) {
  const std::string base = "building: {preset: cs1}\ntrajectory: {duration_s: 30}\n";
  const Scenario s =
      ParseScenario(base, "s.yaml", {"trajectory.duration_s=12", "sensor.depth.rate_hz=6", "stage=cs-mid", "runs=2"});
  EXPECT_EQ(s.duration_s, 12);
  EXPECT_EQ(s.sensor.depth.rate_hz, 6);
  EXPECT_EQ(*s.stage, scenes::Stage::kCsMid);
  EXPECT_EQ(s.runs, 2);
  ExpectError(base, 0, "--set", "key.path=value", {"runs"});
  ExpectError(base, 0, "colour", "unknown key", {"colour=red"});
}

TEST(Scenario, BadInputNamesFileLineAndKey) {
  ExpectError("building: {preset: cs1}\ncolor: red\n", 2, "color", "unknown key");
  ExpectError("building: {preset: cs1, bim: x.ifc}\n", 1, "building", "exactly one");
  ExpectError("building: {preset: cs1}\nruns: many\n", 2, "runs", "must be an integer");
  ExpectError("building: {preset: cs1}\ntrajectory: {path_length_m: 10}\n", 2, "trajectory.duration_s",
              "needs duration_s");
  ExpectError("building: {preset: cs1}\nprior: {deviate: extreme}\n", 2, "prior.deviate", "moderate, severe");
  ExpectError("building: {preset: cs1}\ninit_walls: [W01]\n", 2, "init_walls", "exactly two");
  ExpectError("building: {preset: cs1}\nsensor: {depth: {fps: 30}}\n", 2, "sensor.depth.fps", "unknown key");
  ExpectError("stage: cs-mid\n", 0, "building", "missing");
  ExpectError("building: {preset: cs1}\nrender: {motion_blur_samples: 0}\n", 2, "render.motion_blur_samples",
              "[1, 16]");
  ExpectError("building: {preset: cs1}\nrender: {blur: 2}\n", 2, "render.blur", "unknown key");
  ExpectError("building: {preset: cs1}\ntrajectory: {walk: {pause_s: -1}}\n", 2, "trajectory.walk", "pause_s");
  ExpectError("building: {preset: cs1}\ntrajectory: {walk: {seed: -1}}\n", 2, "trajectory.walk.seed", "non-negative");
}

// The simulator's first stage, which run, detect, walk-stats and sim export|render share.
TEST(Scenario, SetupWalksTheRequestedLengthAndTime) {
  const SimulatedSetup a = BuildSimulated(
      ParseScenario("building: {preset: cs1}\ntrajectory: {path_length_m: 25, duration_s: 150}\n", "a.yaml"));
  EXPECT_NEAR(a.trajectory.PathLength(), 25.0, 1e-9);
  EXPECT_NEAR((a.trajectory.end_ns() - a.trajectory.start_ns()) * 1e-9, 150.0, 1e-6);
  EXPECT_EQ(a.scene.plan.walls.size(), a.plan.walls.size());
  const SimulatedSetup b =
      BuildSimulated(ParseScenario("building: {preset: cs1}\ntrajectory: {waypoints: [[1, 1], [3, 1.5]]}\n", "b.yaml"));
  EXPECT_NEAR(b.trajectory.PathLength(), std::hypot(2.0, 0.5), 1e-9);
  EXPECT_NEAR(b.trajectory.PoseAt(b.trajectory.end_ns()).translation().x(), 3.0, 1e-9);
  bimslam::testing::ExpectInputError(
      [] { BuildSimulated(ParseScenario("building: {preset: cs1}\ninit_walls: [W01, X99]\n", "c.yaml")); }, "c.yaml", 0,
      "init_walls", "no wall 'X99'", "");
  // Run k's frames are those of noise seed seed + k, with the scenario's timing and blur.
  const Scenario s = ParseScenario("building: {preset: cs1}\nseed: 4\nrender: {motion_blur_samples: 2}\n", "d.yaml");
  EXPECT_EQ(ExportSettingsOf(s, 3).seed, 7u);
  EXPECT_EQ(ExportSettingsOf(s, 0).motion_blur_samples, 2);
  EXPECT_EQ(RenderOptionsOf(s).motion_blur_samples, 2);
}

TEST(Scenario, BundledScenariosParse) {
  for (const char* path :
       {"scenarios/default.yaml", "scenarios/paper/office1-1.yaml", "scenarios/paper/cs3-furn.yaml"}) {
    const Scenario s = LoadScenario(bimslam::testing::SourcePath(path));
    EXPECT_FALSE(s.preset.empty()) << path;
  }
  const Scenario cs1 = LoadScenario(bimslam::testing::SourcePath("scenarios/paper/cs1.yaml"));
  EXPECT_EQ(cs1.path_length_m, 51);  // the paper's table
  EXPECT_EQ(cs1.duration_s, 377);
  EXPECT_EQ(cs1.mode, "bim");  // the paper's method, with its parameters
  EXPECT_DOUBLE_EQ(cs1.slam.bim.tau_p, 0.77);
  EXPECT_DOUBLE_EQ(cs1.slam.bim.alpha, 0.70);
}

}  // namespace
}  // namespace bimslam::bench
