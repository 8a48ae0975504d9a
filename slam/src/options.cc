#include "bimslam/slam/options.h"

#include <sstream>

namespace bimslam::slam {
namespace {

template <typename T>
void Require(bool ok, const char* field, const char* rule, T value, std::vector<std::string>* problems) {
  if (ok) return;
  std::ostringstream s;
  s << field << " must be " << rule << " (is " << value << ")";
  problems->push_back(s.str());
}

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
  Require(virtual_baseline_m > 0.0 && virtual_baseline_m < 1.0, "virtual_baseline_m", "in (0, 1)", virtual_baseline_m, &p);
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

std::vector<std::string> SystemOptions::Validate() const {
  std::vector<std::string> p;
  Append("extractor.", extractor.Validate(), &p);
  Append("tracker.", tracker.Validate(), &p);
  Append("mapping.", mapping.Validate(), &p);
  return p;
}

}  // namespace bimslam::slam
