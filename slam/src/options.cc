#include "bimslam/slam/options.h"

#include "require.h"

#include <sstream>

namespace bimslam::slam {
namespace {

void Append(const std::string& prefix, const std::vector<std::string>& from, std::vector<std::string>* to) {
  for (const auto& p : from) to->push_back(prefix + p);
}

}  // namespace

std::vector<std::string> ExtractorOptions::Validate() const {
  std::vector<std::string> p;
  Require(features >= 50 && features <= 20000, "features", "in [50, 20000]", features, &p);
  Require(scale_factor > 1.0 && scale_factor <= 2.0, "scale_factor", "in (1, 2]", scale_factor, &p);
  Require(levels >= 1 && levels <= 12, "levels", "in [1, 12]", levels, &p);
  Require(fast_threshold >= 1 && fast_threshold <= 255, "fast_threshold", "in [1, 255]", fast_threshold, &p);
  Require(fast_min_threshold >= 1 && fast_min_threshold <= fast_threshold, "fast_min_threshold",
          "in [1, fast_threshold]", fast_min_threshold, &p);
  return p;
}

std::vector<std::string> TrackerOptions::Validate() const {
  std::vector<std::string> p;
  Require(virtual_baseline_m > 0.0 && virtual_baseline_m < 1.0, "virtual_baseline_m", "in (0, 1)", virtual_baseline_m,
          &p);
  Require(close_depth_baselines > 0.0, "close_depth_baselines", "positive", close_depth_baselines, &p);
  Require(max_depth_m > 0.0, "max_depth_m", "positive", max_depth_m, &p);
  Require(min_initial_keypoints >= 10, "min_initial_keypoints", ">= 10", min_initial_keypoints, &p);
  Require(min_inliers >= 6, "min_inliers", ">= 6", min_inliers, &p);
  Require(min_inliers_after_relocalisation >= min_inliers, "min_inliers_after_relocalisation", ">= min_inliers",
          min_inliers_after_relocalisation, &p);
  Require(keyframe_max_interval_frames >= 1, "keyframe_max_interval_frames", ">= 1", keyframe_max_interval_frames, &p);
  Require(keyframe_tracked_ratio > 0.0 && keyframe_tracked_ratio < 1.0, "keyframe_tracked_ratio", "in (0, 1)",
          keyframe_tracked_ratio, &p);
  Require(local_keyframes_max >= 1, "local_keyframes_max", ">= 1", local_keyframes_max, &p);
  Require(relocalisation_candidates >= 1, "relocalisation_candidates", ">= 1", relocalisation_candidates, &p);
  Require(lost_frames_before_new_map >= 0, "lost_frames_before_new_map", ">= 0", lost_frames_before_new_map, &p);
  Require(relocalisation_max_speed_m_s > 0.0, "relocalisation_max_speed_m_s", "positive", relocalisation_max_speed_m_s,
          &p);
  Require(relocalisation_max_turn_rad_s > 0.0, "relocalisation_max_turn_rad_s", "positive",
          relocalisation_max_turn_rad_s, &p);
  Require(relocalisation_local_s >= 0.0, "relocalisation_local_s", ">= 0", relocalisation_local_s, &p);
  for (const std::string& q : dead_reckoning.Validate()) p.push_back("dead_reckoning." + q);
  for (const std::string& q : imu.Validate()) p.push_back("imu." + q);
  return p;
}

std::vector<std::string> ImuOptions::Validate() const {
  std::vector<std::string> p;
  Require(max_lost_s >= 0.0, "max_lost_s", ">= 0", max_lost_s, &p);
  Require(max_extrapolated_s >= 0.0, "max_extrapolated_s", ">= 0", max_extrapolated_s, &p);
  Require(bias_time_constant_s > 0.0, "bias_time_constant_s", "positive", bias_time_constant_s, &p);
  return p;
}

std::vector<std::string> DeadReckoningOptions::Validate() const {
  std::vector<std::string> p;
  Require(working_width_px >= 64, "working_width_px", ">= 64", working_width_px, &p);
  Require(min_depth_m > 0.0, "min_depth_m", "positive", min_depth_m, &p);
  Require(max_depth_m > min_depth_m, "max_depth_m", "> min_depth_m", max_depth_m, &p);
  Require(max_step_m > 0.0, "max_step_m", "positive", max_step_m, &p);
  Require(max_step_rad > 0.0 && max_step_rad < 3.14159265358979323846, "max_step_rad", "in (0, pi)", max_step_rad, &p);
  Require(min_stability >= 0.0 && min_stability <= 1.0, "min_stability", "in [0, 1]", min_stability, &p);
  Require(noise_at_1m > 0.0, "noise_at_1m", "positive", noise_at_1m, &p);
  Require(max_frames >= 1, "max_frames", ">= 1", max_frames, &p);
  Require(frames_before_keyframe >= 0, "frames_before_keyframe", ">= 0", frames_before_keyframe, &p);
  Require(min_keyframe_keypoints >= 10, "min_keyframe_keypoints", ">= 10", min_keyframe_keypoints, &p);
  return p;
}

std::vector<std::string> MappingOptions::Validate() const {
  std::vector<std::string> p;
  Require(local_ba_window >= 1, "local_ba_window", ">= 1", local_ba_window, &p);
  Require(local_ba_max_fixed >= 0, "local_ba_max_fixed", ">= 0", local_ba_max_fixed, &p);
  Require(local_ba_iterations >= 0, "local_ba_iterations", ">= 0", local_ba_iterations, &p);
  Require(local_ba_refine_iterations >= 0, "local_ba_refine_iterations", ">= 0", local_ba_refine_iterations, &p);
  Require(triangulation_neighbours >= 0, "triangulation_neighbours", ">= 0", triangulation_neighbours, &p);
  Require(keyframe_redundancy > 0.0 && keyframe_redundancy <= 1.0, "keyframe_redundancy", "in (0, 1]",
          keyframe_redundancy, &p);
  return p;
}

void SystemOptions::SetDepthNoise(double noise_at_1m) {
  tracker.dead_reckoning.noise_at_1m = noise_at_1m;
  walls.geometric.noise_at_1m = noise_at_1m;
  walls.detector.noise_at_1m = noise_at_1m;
  gravity.noise_at_1m = noise_at_1m;
  loop.depth_noise_at_1m = noise_at_1m;
}

std::vector<std::string> SystemOptions::Validate() const {
  std::vector<std::string> p;
  Append("extractor.", extractor.Validate(), &p);
  Append("tracker.", tracker.Validate(), &p);
  Append("mapping.", mapping.Validate(), &p);
  Append("walls.", walls.Validate(), &p);
  Append("bim.", bim.Validate(), &p);
  Append("gravity.", gravity.Validate(), &p);
  Append("loop.", loop.Validate(), &p);
  if (bim.enabled && !walls.enabled) p.push_back("bim.enabled needs walls.enabled");
  return p;
}

std::vector<std::string> LoopOptions::Validate() const {
  std::vector<std::string> p;
  Require(max_candidates >= 1, "max_candidates", ">= 1", max_candidates, &p);
  Require(min_votes >= 1, "min_votes", ">= 1", min_votes, &p);
  Require(min_age_s >= 0.0, "min_age_s", ">= 0", min_age_s, &p);
  Require(consistency >= 1, "consistency", ">= 1", consistency, &p);
  Require(min_hypothesis_inliers >= 3, "min_hypothesis_inliers", ">= 3", min_hypothesis_inliers, &p);
  Require(min_matches >= min_hypothesis_inliers, "min_matches", ">= min_hypothesis_inliers", min_matches, &p);
  Require(min_inliers >= min_hypothesis_inliers, "min_inliers", ">= min_hypothesis_inliers", min_inliers, &p);
  Require(merge_min_hypothesis_inliers >= 3, "merge_min_hypothesis_inliers", ">= 3", merge_min_hypothesis_inliers, &p);
  Require(merge_min_matches >= merge_min_hypothesis_inliers, "merge_min_matches", ">= merge_min_hypothesis_inliers",
          merge_min_matches, &p);
  Require(guided_radius_px > 0.0, "guided_radius_px", "positive", guided_radius_px, &p);
  Require(chi2_threshold > 0.0, "chi2_threshold", "positive", chi2_threshold, &p);
  Require(depth_noise_at_1m > 0.0, "depth_noise_at_1m", "positive", depth_noise_at_1m, &p);
  Require(max_drift_ratio >= 0.0, "max_drift_ratio", ">= 0", max_drift_ratio, &p);
  Require(drift_slack_m >= 0.0, "drift_slack_m", ">= 0", drift_slack_m, &p);
  Require(max_drift_deg_per_m >= 0.0, "max_drift_deg_per_m", ">= 0", max_drift_deg_per_m, &p);
  Require(drift_slack_deg >= 0.0, "drift_slack_deg", ">= 0", drift_slack_deg, &p);
  Require(min_covisibility_edge >= 1, "min_covisibility_edge", ">= 1", min_covisibility_edge, &p);
  Require(pose_graph_iterations >= 1, "pose_graph_iterations", ">= 1", pose_graph_iterations, &p);
  return p;
}

std::vector<std::string> GravityOptions::Validate() const {
  std::vector<std::string> p;
  // Frames wait for the window: longer than a few seconds is no longer a start.
  Require(accelerometer_window_s > 0.0 && accelerometer_window_s <= 10.0, "accelerometer_window_s", "in (0, 10]",
          accelerometer_window_s, &p);
  Require(max_accelerometer_error_deg > 0.0 && max_accelerometer_error_deg < 90.0, "max_accelerometer_error_deg",
          "in (0, 90)", max_accelerometer_error_deg, &p);
  Require(max_tilt_deg > 0.0 && max_tilt_deg < 90.0, "max_tilt_deg", "in (0, 90)", max_tilt_deg, &p);
  Require(min_drop_m >= 0.0, "min_drop_m", ">= 0", min_drop_m, &p);
  Require(max_spread_deg > 0.0 && max_spread_deg < 45.0, "max_spread_deg", "in (0, 45)", max_spread_deg, &p);
  Require(min_cells >= 1, "min_cells", ">= 1", min_cells, &p);
  Require(noise_at_1m > 0.0, "noise_at_1m", "positive", noise_at_1m, &p);
  Require(level_max_deg > 0.0 && level_max_deg < 90.0, "level_max_deg", "in (0, 90)", level_max_deg, &p);
  Require(level_sigma_floor_deg > 0.0, "level_sigma_floor_deg", "positive", level_sigma_floor_deg, &p);
  return p;
}

std::vector<std::string> OracleSegmenterOptions::Validate() const {
  std::vector<std::string> p;
  const auto probability = [&](double v, const char* name) { Require(v >= 0.0 && v <= 1.0, name, "in [0, 1]", v, &p); };
  probability(miss_probability, "miss_probability");
  probability(hole_probability, "hole_probability");
  probability(bleed_probability, "bleed_probability");
  probability(false_positive_probability, "false_positive_probability");
  Require(border_pixels >= 0 && border_pixels <= 20, "border_pixels", "in [0, 20]", border_pixels, &p);
  return p;
}

std::vector<std::string> NetworkSegmenterOptions::Validate() const {
  std::vector<std::string> p;
  const auto probability = [&](double v, const char* name) { Require(v >= 0.0 && v <= 1.0, name, "in [0, 1]", v, &p); };
  Require(border_pixels >= 0 && border_pixels <= 20, "border_pixels", "in [0, 20]", border_pixels, &p);
  probability(miss_probability, "miss_probability");
  Require(small_wall_share >= 0.0 && small_wall_share < 1.0, "small_wall_share", "in [0, 1)", small_wall_share, &p);
  probability(clutter_miss_probability, "clutter_miss_probability");
  probability(false_positive_probability, "false_positive_probability");
  return p;
}

std::vector<std::string> GeometricSegmenterOptions::Validate() const {
  std::vector<std::string> p;
  Require(cell_pixels >= 4 && cell_pixels <= 64, "cell_pixels", "in [4, 64]", cell_pixels, &p);
  Require(noise_at_1m > 0.0, "noise_at_1m", "positive", noise_at_1m, &p);
  Require(max_depth_m > 0.0, "max_depth_m", "positive", max_depth_m, &p);
  Require(min_valid_fraction > 0.0 && min_valid_fraction <= 1.0, "min_valid_fraction", "in (0, 1]", min_valid_fraction,
          &p);
  Require(planar_sigmas > 0.0, "planar_sigmas", "positive", planar_sigmas, &p);
  Require(merge_sigmas > 0.0, "merge_sigmas", "positive", merge_sigmas, &p);
  Require(pixel_sigmas > 0.0, "pixel_sigmas", "positive", pixel_sigmas, &p);
  Require(min_region_pixels >= 1, "min_region_pixels", ">= 1", min_region_pixels, &p);
  Require(min_floor_below_camera_m >= 0.0, "min_floor_below_camera_m", ">= 0", min_floor_below_camera_m, &p);
  Require(max_behind_share > 0.0 && max_behind_share <= 1.0, "max_behind_share", "in (0, 1]", max_behind_share, &p);
  Require(edge_gap_pixels >= 1 && edge_gap_pixels <= 16, "edge_gap_pixels", "in [1, 16]", edge_gap_pixels, &p);
  Require(behind_min_m >= 0.0, "behind_min_m", ">= 0", behind_min_m, &p);
  Require(max_before_wall_m >= 0.0, "max_before_wall_m", ">= 0", max_before_wall_m, &p);
  Require(before_wall_sigmas >= 0.0, "before_wall_sigmas", ">= 0", before_wall_sigmas, &p);
  Require(before_wall_min_m >= 0.0, "before_wall_min_m", ">= 0", before_wall_min_m, &p);
  Require(vertical_tolerance_deg > 0.0 && vertical_tolerance_deg < 45.0, "vertical_tolerance_deg", "in (0, 45)",
          vertical_tolerance_deg, &p);
  Require(floor_tolerance_deg > 0.0 && floor_tolerance_deg < 45.0, "floor_tolerance_deg", "in (0, 45)",
          floor_tolerance_deg, &p);
  return p;
}

std::vector<std::string> WallDetectorOptions::Validate() const {
  std::vector<std::string> p;
  Require(sample_stride >= 1 && sample_stride <= 16, "sample_stride", "in [1, 16]", sample_stride, &p);
  Require(ransac_iterations >= 1, "ransac_iterations", ">= 1", ransac_iterations, &p);
  Require(noise_at_1m > 0.0, "noise_at_1m", "positive", noise_at_1m, &p);
  Require(min_inlier_band_m > 0.0, "min_inlier_band_m", "positive", min_inlier_band_m, &p);
  Require(inlier_band_sigmas > 0.0, "inlier_band_sigmas", "positive", inlier_band_sigmas, &p);
  Require(min_inlier_fraction > 0.0 && min_inlier_fraction <= 1.0, "min_inlier_fraction", "in (0, 1]",
          min_inlier_fraction, &p);
  Require(min_points >= 3, "min_points", ">= 3", min_points, &p);
  Require(min_length_m >= 0.0, "min_length_m", ">= 0", min_length_m, &p);
  Require(min_height_m >= 0.0, "min_height_m", ">= 0", min_height_m, &p);
  Require(max_tilt_deg > 0.0 && max_tilt_deg < 45.0, "max_tilt_deg", "in (0, 45)", max_tilt_deg, &p);
  Require(max_depth_m > 0.0, "max_depth_m", "positive", max_depth_m, &p);
  Require(max_normal_sigma_deg > 0.0, "max_normal_sigma_deg", "positive", max_normal_sigma_deg, &p);
  Require(max_planes_per_region >= 1 && max_planes_per_region <= 8, "max_planes_per_region", "in [1, 8]",
          max_planes_per_region, &p);
  Require(further_plane_min_share > 0.0 && further_plane_min_share < 1.0, "further_plane_min_share", "in (0, 1)",
          further_plane_min_share, &p);
  return p;
}

std::vector<std::string> WallsOptions::Validate() const {
  std::vector<std::string> p;
  Append("network.", network.Validate(), &p);
  Append("oracle.", oracle.Validate(), &p);
  Append("geometric.", geometric.Validate(), &p);
  Append("detector.", detector.Validate(), &p);
  Require(associate_angle_deg > 0.0 && associate_angle_deg < 45.0, "associate_angle_deg", "in (0, 45)",
          associate_angle_deg, &p);
  Require(associate_distance_m > 0.0, "associate_distance_m", "positive", associate_distance_m, &p);
  Require(associate_gap_m >= 0.0, "associate_gap_m", ">= 0", associate_gap_m, &p);
  Require(wall_sigma_scale > 0.0, "wall_sigma_scale", "positive", wall_sigma_scale, &p);
  Require(huber_width > 0.0, "huber_width", "positive", huber_width, &p);
  Require(structural_every_keyframes >= 1, "structural_every_keyframes", ">= 1", structural_every_keyframes, &p);
  Require(point_on_wall_band_m > 0.0, "point_on_wall_band_m", "positive", point_on_wall_band_m, &p);
  Require(point_on_wall_sigma_m > 0.0, "point_on_wall_sigma_m", "positive", point_on_wall_sigma_m, &p);
  return p;
}

}  // namespace bimslam::slam
