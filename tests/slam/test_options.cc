// Validate() of every SLAM options struct: defaults are valid, each bad field is reported by name.
#include "bimslam/slam/options.h"

#include <gtest/gtest.h>

#include <functional>

namespace bimslam::slam {
namespace {

bool Mentions(const std::vector<std::string>& problems, const std::string& field) {
  for (const std::string& p : problems) {
    if (p.rfind(field + " ", 0) == 0) return true;
  }
  return false;
}

TEST(SlamOptions, DefaultsAreValid) {
  EXPECT_TRUE(SystemOptions{}.Validate().empty());
  SystemOptions threaded;
  threaded.threaded = true;
  EXPECT_TRUE(threaded.Validate().empty());
}

TEST(SlamOptions, ValidateReportsEveryBadField) {
  struct Case {
    const char* field;
    std::function<void(SystemOptions&)> spoil;
  };
  const std::vector<Case> cases = {
      {"extractor.features", [](SystemOptions& o) { o.extractor.features = 10; }},
      {"extractor.scale_factor", [](SystemOptions& o) { o.extractor.scale_factor = 1.0; }},
      {"extractor.levels", [](SystemOptions& o) { o.extractor.levels = 0; }},
      {"extractor.fast_threshold", [](SystemOptions& o) { o.extractor.fast_threshold = 256; }},
      {"extractor.fast_min_threshold", [](SystemOptions& o) { o.extractor.fast_min_threshold = 0; }},
      {"tracker.virtual_baseline_m", [](SystemOptions& o) { o.tracker.virtual_baseline_m = 0.0; }},
      {"tracker.close_depth_baselines", [](SystemOptions& o) { o.tracker.close_depth_baselines = -1.0; }},
      {"tracker.max_depth_m", [](SystemOptions& o) { o.tracker.max_depth_m = 0.0; }},
      {"tracker.min_initial_keypoints", [](SystemOptions& o) { o.tracker.min_initial_keypoints = 5; }},
      {"tracker.min_inliers", [](SystemOptions& o) { o.tracker.min_inliers = 2; }},
      {"tracker.min_inliers_after_relocalisation",
       [](SystemOptions& o) { o.tracker.min_inliers_after_relocalisation = 1; }},
      {"tracker.keyframe_max_interval_frames", [](SystemOptions& o) { o.tracker.keyframe_max_interval_frames = 0; }},
      {"tracker.keyframe_tracked_ratio", [](SystemOptions& o) { o.tracker.keyframe_tracked_ratio = 1.0; }},
      {"tracker.local_keyframes_max", [](SystemOptions& o) { o.tracker.local_keyframes_max = 0; }},
      {"tracker.relocalisation_candidates", [](SystemOptions& o) { o.tracker.relocalisation_candidates = 0; }},
      {"tracker.lost_frames_before_new_map", [](SystemOptions& o) { o.tracker.lost_frames_before_new_map = -1; }},
      {"tracker.relocalisation_max_speed_m_s", [](SystemOptions& o) { o.tracker.relocalisation_max_speed_m_s = 0.0; }},
      {"tracker.relocalisation_max_turn_rad_s",
       [](SystemOptions& o) { o.tracker.relocalisation_max_turn_rad_s = -1.0; }},
      {"tracker.relocalisation_local_s", [](SystemOptions& o) { o.tracker.relocalisation_local_s = -1.0; }},
      {"tracker.dead_reckoning.working_width_px",
       [](SystemOptions& o) { o.tracker.dead_reckoning.working_width_px = 10; }},
      {"tracker.dead_reckoning.min_depth_m", [](SystemOptions& o) { o.tracker.dead_reckoning.min_depth_m = 0.0; }},
      {"tracker.dead_reckoning.max_depth_m", [](SystemOptions& o) { o.tracker.dead_reckoning.max_depth_m = -1.0; }},
      {"tracker.dead_reckoning.max_step_m", [](SystemOptions& o) { o.tracker.dead_reckoning.max_step_m = 0.0; }},
      {"tracker.dead_reckoning.max_step_rad", [](SystemOptions& o) { o.tracker.dead_reckoning.max_step_rad = 4.0; }},
      {"tracker.dead_reckoning.min_stability", [](SystemOptions& o) { o.tracker.dead_reckoning.min_stability = 2.0; }},
      {"tracker.dead_reckoning.noise_at_1m", [](SystemOptions& o) { o.tracker.dead_reckoning.noise_at_1m = 0.0; }},
      {"tracker.dead_reckoning.max_frames", [](SystemOptions& o) { o.tracker.dead_reckoning.max_frames = 0; }},
      {"tracker.dead_reckoning.frames_before_keyframe",
       [](SystemOptions& o) { o.tracker.dead_reckoning.frames_before_keyframe = -1; }},
      {"tracker.dead_reckoning.min_keyframe_keypoints",
       [](SystemOptions& o) { o.tracker.dead_reckoning.min_keyframe_keypoints = 5; }},
      {"tracker.imu.max_lost_s", [](SystemOptions& o) { o.tracker.imu.max_lost_s = -1.0; }},
      {"tracker.imu.max_extrapolated_s", [](SystemOptions& o) { o.tracker.imu.max_extrapolated_s = -0.5; }},
      {"tracker.imu.bias_time_constant_s", [](SystemOptions& o) { o.tracker.imu.bias_time_constant_s = 0.0; }},
      {"mapping.local_ba_window", [](SystemOptions& o) { o.mapping.local_ba_window = 0; }},
      {"mapping.local_ba_max_fixed", [](SystemOptions& o) { o.mapping.local_ba_max_fixed = -1; }},
      {"mapping.local_ba_iterations", [](SystemOptions& o) { o.mapping.local_ba_iterations = -1; }},
      {"mapping.local_ba_refine_iterations", [](SystemOptions& o) { o.mapping.local_ba_refine_iterations = -1; }},
      {"mapping.triangulation_neighbours", [](SystemOptions& o) { o.mapping.triangulation_neighbours = -1; }},
      {"mapping.keyframe_redundancy", [](SystemOptions& o) { o.mapping.keyframe_redundancy = 0.0; }},
      {"gravity.accelerometer_window_s", [](SystemOptions& o) { o.gravity.accelerometer_window_s = 0.0; }},
      {"gravity.max_accelerometer_error_deg", [](SystemOptions& o) { o.gravity.max_accelerometer_error_deg = 90.0; }},
      {"gravity.max_tilt_deg", [](SystemOptions& o) { o.gravity.max_tilt_deg = 0.0; }},
      {"walls.network.border_pixels", [](SystemOptions& o) { o.walls.network.border_pixels = 21; }},
      {"walls.network.miss_probability", [](SystemOptions& o) { o.walls.network.miss_probability = -0.1; }},
      {"walls.network.small_wall_share", [](SystemOptions& o) { o.walls.network.small_wall_share = 1.0; }},
      {"walls.network.clutter_miss_probability",
       [](SystemOptions& o) { o.walls.network.clutter_miss_probability = 2.0; }},
      {"walls.network.false_positive_probability",
       [](SystemOptions& o) { o.walls.network.false_positive_probability = 1.1; }},
      {"walls.oracle.miss_probability", [](SystemOptions& o) { o.walls.oracle.miss_probability = 1.5; }},
      {"walls.oracle.border_pixels", [](SystemOptions& o) { o.walls.oracle.border_pixels = -1; }},
      {"walls.detector.max_planes_per_region", [](SystemOptions& o) { o.walls.detector.max_planes_per_region = 0; }},
      {"walls.detector.further_plane_min_share",
       [](SystemOptions& o) { o.walls.detector.further_plane_min_share = 0.0; }},
  };
  SystemOptions all_bad;
  for (const Case& c : cases) {
    SystemOptions one_bad;
    c.spoil(one_bad);
    const auto problems = one_bad.Validate();
    EXPECT_EQ(problems.size(), 1u) << c.field;
    EXPECT_TRUE(Mentions(problems, c.field)) << c.field << ": " << (problems.empty() ? "" : problems.front());
    c.spoil(all_bad);
  }
  // All at once: every one is reported, not just the first.
  const auto problems = all_bad.Validate();
  EXPECT_EQ(problems.size(), cases.size());
  for (const Case& c : cases) EXPECT_TRUE(Mentions(problems, c.field)) << c.field;
}

}  // namespace
}  // namespace bimslam::slam
