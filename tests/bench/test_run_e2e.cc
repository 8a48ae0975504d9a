// The default scenario end to end (label e2e), shortened: scene, simulated frames, a peer,
// scoring and the outputs a user reads.
#include <gtest/gtest.h>

#include <algorithm>

#include "bimslam/bench/runner.h"
#include "bimslam/bench/summary.h"
#include "bimslam/bim/io.h"
#include "bimslam/core/trajectory_io.h"
#include "support/test_support.h"

namespace bimslam::bench {
namespace {

TEST(RunE2e, DefaultScenarioWithAPeer) {
  bimslam::testing::TempDir dir;
  const Scenario s = LoadScenario(bimslam::testing::SourcePath("scenarios/default.yaml"),
                                  {"trajectory.duration_s=8", "trajectory.path_length_m=0.8"});
  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(2);
  const RunResult r = RunScenario(s, s.mode, 0, device, pool, dir.File("run"));
  EXPECT_EQ(r.frames, 121u);  // 8 s at 15 Hz, both ends
  // Up from the simulated accelerometer, refined by the floor: the first second (15 frames)
  // waits for the accelerometer's window, every frame after it is tracked.
  EXPECT_EQ(r.gravity, "accelerometer + level surfaces");
  EXPECT_NEAR(r.tracked_fraction, (121.0 - 15.0) / 121.0, 1e-12);
  ASSERT_TRUE(r.ate_rmse_m);
  // Over 0.8 m the SLAM drifts by centimetres, not decimetres.
  EXPECT_EQ(s.mode, "bim");
  EXPECT_LT(*r.ate_rmse_m, 0.1);
  // The bim mode tried to align at its keyframes and scored its walls.
  EXPECT_TRUE(r.runtime.align_ms);
  EXPECT_TRUE(r.wall_matching);
  // Its detections against the labels, with the default geometric segmenter: on the bare walls
  // of cs1 nearly all are right and about half the faces in view are found (over these 8 s:
  // 99 % / 54 %; the oracle, an upper bound, 80 % / 85 %); a detection scored in the wrong
  // frame, or with the faces' sides swapped, would be right almost never.
  ASSERT_TRUE(r.wall_detection);
  EXPECT_EQ(r.wall_detection->frames, 121u);
  EXPECT_GT(r.wall_detection->detections, 100u);
  ASSERT_TRUE(r.wall_detection->precision && r.wall_detection->recall);
  EXPECT_GT(*r.wall_detection->precision, 0.7);
  EXPECT_GT(*r.wall_detection->recall, 0.4);
  // The stable map walls lie on their faces, once the map is carried into the ground truth with
  // the trajectory's alignment. On this straight 0.8 m walk that alignment cannot see a roll
  // about the walking direction (the positions lie on a line): it rolls the map by 15 degrees,
  // which tilts the walls along the path by as much (over 30 s the walk turns, and there the walls
  // mode's stable walls are within 1.3 degrees). A wall on its other face, or in
  // another frame, would be 90-180 degrees off.
  ASSERT_TRUE(r.map_wall_planes);
  ASSERT_GT(r.map_wall_planes->stable_angle_deg.count, 0u);
  EXPECT_LT(r.map_wall_planes->stable_angle_deg.max, 20.0);
  EXPECT_LT(r.map_wall_planes->stable_offset_m.median, 0.1);
  // The dense cloud of its keyframes' depth scores like the map points: centimetres.
  ASSERT_TRUE(r.dense_error_bim && r.dense_error_bim->valid());
  EXPECT_GT(*r.dense_keyframes, 0u);
  EXPECT_LT(r.dense_error_bim->stats.median, 0.1);
  EXPECT_LT(r.dense_error_as_built->stats.median, 0.1);
  const std::string metrics = bimslam::testing::ReadText(dir.File("run/metrics.json"));
  for (const char* key :
       {"\"scenario\": \"default\"", "\"mode\": \"bim\"", "\"tracked_fraction\"", "\"ate_rmse_m\"",
        "\"ate_bim_frame_rmse_m\"", "\"rpe_m_per_m\"", "\"map_rmse_m\"", "\"wall_matching\"", "\"precision_coplanar\"",
        "\"match_rate\"", "\"opt_calls\"", "\"align_ms\"", "\"runtime\"", "\"version\"", "\"dense_map_rmse_m\"",
        "\"wall_detection\"", "\"recall\"", "\"map_wall_planes\"", "\"stable_angle_deg\""}) {
    EXPECT_NE(metrics.find(key), std::string::npos) << key;
  }
  EXPECT_EQ(ReadTumTrajectory(dir.File("run/trajectory.tum")).size(), 106u);  // from the second on
  EXPECT_EQ(ReadTumTrajectory(dir.File("run/groundtruth.tum")).size(), 121u);
  EXPECT_FALSE(bim::LoadJson(dir.File("run/bim_prior.json")).walls.empty());
  for (const char* figure : {"run/plan_overlay.png", "run/ate_over_time.png", "run/overview.png"}) {
    EXPECT_EQ(bimslam::testing::ReadText(dir.File(figure)).substr(1, 3), "PNG") << figure;
  }
  WriteSummary({r}, dir.File("summary"));
  const std::string summary = bimslam::testing::ReadText(dir.File("summary/summary.md"));
  EXPECT_NE(summary.find("| default |"), std::string::npos) << summary;
  EXPECT_NE(summary.find("### default"), std::string::npos) << summary;
  EXPECT_NE(summary.find("| detection precision | detection recall |"), std::string::npos) << summary;
  // The sequence row: what the 8 s walk covers, as DescribeScenario finds it without rendering.
  ASSERT_TRUE(r.sequence);
  const SequenceStats q = DescribeScenario(s);
  EXPECT_EQ(r.sequence->walls_in_view, q.walls_in_view);
  EXPECT_FALSE(q.spaces.empty());
  char row[96];
  std::snprintf(row, sizeof(row), "| default | %zu | %zu | %.0f |", q.walls_in_view.size(), q.spaces.size(), q.area_m2);
  EXPECT_NE(summary.find(row), std::string::npos) << summary;
  EXPECT_NE(metrics.find("\"walls_in_view\": " + std::to_string(q.walls_in_view.size())), std::string::npos);
  const std::string detections = bimslam::testing::ReadText(dir.File("run/detections.csv"));
  EXPECT_EQ(detections.rfind("t_s,label,face,label_share,depth_m,angle_deg,offset_m,", 0), 0u);
  EXPECT_EQ(static_cast<size_t>(std::count(detections.begin(), detections.end(), '\n')),
            r.wall_detection->detections + 1);
  EXPECT_NE(bimslam::testing::ReadText(dir.File("summary/summary.csv")).find("default,bim"), std::string::npos);
}

// A SLAM mode's map goes into the scores and the outputs: map RMSE against the BIM and the
// as-built walls, map.ply and dense.ply, and the overview.
TEST(RunE2e, DefaultScenarioWithTheOrbModeScoresItsMap) {
  bimslam::testing::TempDir dir;
  const Scenario s = LoadScenario(bimslam::testing::SourcePath("scenarios/default.yaml"),
                                  {"trajectory.duration_s=8", "trajectory.path_length_m=0.8"});
  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(2);
  const RunResult r = RunScenario(s, "orb", 0, device, pool, dir.File("run"));
  ASSERT_TRUE(r.map_error_bim && r.map_error_as_built);
  ASSERT_GT(r.map_error_bim->points, 100u);
  // Most map points lie on walls (about 2 cm off here); floor and clutter points add a tail. A map
  // in the wrong frame would be metres off.
  EXPECT_LT(r.map_error_bim->stats.median, 0.1);
  EXPECT_LT(r.map_error_as_built->stats.median, 0.1);
  // Its dense cloud too; it detects no walls, so there is nothing to score there.
  ASSERT_TRUE(r.dense_error_as_built && r.dense_error_as_built->valid());
  EXPECT_LT(r.dense_error_as_built->stats.median, 0.1);
  EXPECT_FALSE(r.wall_detection);
  EXPECT_FALSE(r.map_wall_planes);
  const std::string metrics = bimslam::testing::ReadText(dir.File("run/metrics.json"));
  EXPECT_EQ(metrics.find("\"map_rmse_m\": null"), std::string::npos) << metrics;
  const std::string ply = bimslam::testing::ReadText(dir.File("run/map.ply"));
  EXPECT_NE(ply.find("element vertex " + std::to_string(r.map_error_bim->points) + "\n"), std::string::npos);
  const std::string dense = bimslam::testing::ReadText(dir.File("run/dense.ply"));
  EXPECT_NE(dense.find("element vertex " + std::to_string(r.dense_error_as_built->points) + "\n"), std::string::npos);
  EXPECT_EQ(bimslam::testing::ReadText(dir.File("run/overview.png")).substr(1, 3), "PNG");
}

TEST(Summary, BestInBoldAndFailuresAsDashes) {
  const auto run = [](const char* mode, double tracked, double ate) {
    RunResult r;
    r.scenario = "s1";
    r.mode = mode;
    r.seed = 1;
    r.frames = 100;
    r.tracked_fraction = tracked;
    r.ate_rmse_m = ate;
    return r;
  };
  const RunResult a = run("m1", 1.0, 0.02), b = run("m2", 1.0, 0.01);
  const RunResult c = run("m3", 0.3, 0.001);  // tracked 30 %: failed
  const std::string md = SummaryMarkdown({a, b, c});
  EXPECT_NE(md.find("| s1 | 20.0 | **10.0** | – |"), std::string::npos) << md;
  // Per scenario, one row per mode; the failed run's accuracy is a dash, its tracked share is not.
  EXPECT_NE(md.find("### s1\n"), std::string::npos) << md;
  EXPECT_NE(md.find("| m3 | – | – | – | 30.0 % |"), std::string::npos) << md;
  EXPECT_NE(md.find("| m1 | 20.0 | – | – | 100.0 % |"), std::string::npos) << md;
}

}  // namespace
}  // namespace bimslam::bench
