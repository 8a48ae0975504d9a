// Options of the SLAM core, as plain structs with the defaults of ORB-SLAM3's RGB-D settings;
// each Validate() lists every problem in words. YAML is read in bench/, never here.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bimslam/slam/walls.h"

namespace bimslam::slam {

struct ExtractorOptions {
  int features = 1000;          // per frame, spread over the image and the pyramid
  double scale_factor = 1.2;
  int levels = 8;
  int fast_threshold = 20;      // FAST threshold, and the lower one for cells with nothing
  int fast_min_threshold = 7;
  std::vector<std::string> Validate() const;
};

struct TrackerOptions {
  // Virtual stereo baseline b for u_r = u - b f / z. RGB-D cameras have no right image; this
  // sets how strongly depth weighs against the pixel position (ORB-SLAM's bf / fx).
  double virtual_baseline_m = 0.075;
  // Points closer than this many baselines are "close": their depth is trusted (40 b ~ 3 m).
  double close_depth_baselines = 40.0;
  double max_depth_m = 10.0;            // depth beyond this is ignored
  // Keypoints with depth to start a map. ORB-SLAM asks 500 of 1000 on 640x480; bare site walls at
  // lower resolution give a few hundred at best, and tracking needs only min_inliers.
  int min_initial_keypoints = 150;
  int min_inliers = 30;                 // to call a frame tracked
  int min_inliers_after_relocalisation = 50;
  int keyframe_max_interval_frames = 30;  // a keyframe at least this often (at ~30 Hz: 1 s)
  double keyframe_tracked_ratio = 0.75;   // of the reference keyframe's points
  int local_keyframes_max = 80;
  int relocalisation_candidates = 5;
  // Frames of failed relocalisation before a new map is started where the camera was last.
  int lost_frames_before_new_map = 5;
  std::vector<std::string> Validate() const;
};

struct MappingOptions {
  int local_ba_window = 10;          // covisible keyframes optimised with the new one
  int local_ba_max_fixed = 20;       // keyframes that see the window's points, held fixed
  int local_ba_iterations = 5;       // with the robust kernel, then again without outliers
  int local_ba_refine_iterations = 10;
  int triangulation_neighbours = 10;
  double keyframe_redundancy = 0.9;  // culled when this share of its points is seen 3+ times
  bool cull_keyframes = true;
  std::vector<std::string> Validate() const;
};

struct SystemOptions {
  // inline: tracking and mapping in the caller's thread, bit-identical for the same input;
  // threaded: mapping in its own thread, as a robot runs it.
  bool threaded = false;
  ExtractorOptions extractor;
  TrackerOptions tracker;
  MappingOptions mapping;
  WallsOptions walls;  // enabled: the walls mode
  std::vector<std::string> Validate() const;
};

}  // namespace bimslam::slam
