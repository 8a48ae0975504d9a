// Options of the SLAM core, as plain structs with the defaults of ORB-SLAM3's RGB-D settings;
// each Validate() lists every problem in words. YAML is read in bench/, never here.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bimslam/slam/bim_prior.h"
#include "bimslam/slam/walls.h"

namespace bimslam::slam {

struct ExtractorOptions {
  int features = 1000;  // per frame, spread over the image and the pyramid
  double scale_factor = 1.2;
  int levels = 8;
  int fast_threshold = 20;  // FAST threshold, and the lower one for cells with nothing
  int fast_min_threshold = 7;
  template <typename V>
  void VisitFields(V& v) {
    v("features", features);
    v("scale_factor", scale_factor);
    v("levels", levels);
    v("fast_threshold", fast_threshold);
    v("fast_min_threshold", fast_min_threshold);
  }
  std::vector<std::string> Validate() const;
};

// Dead reckoning on the depth where the features lose the map (bare walls, a dark corner): the
// pose carries on by RGB-D odometry between consecutive frames until the features find the map
// again, or a keyframe is started where the camera then is, in the same map.
struct DeadReckoningOptions {
  bool enabled = true;
  int working_width_px = 212;  // frames are halved until narrower than twice this
  double min_depth_m = 0.2;    // the D435i's near limit
  double max_depth_m = 4.0;    // beyond, its z^2 error and dropout make depth poor for ICP
  // A step between two frames beyond these is a failed solve, not motion: a handheld camera
  // moves at most ~0.6 m/s and turns ~1.5 rad/s, i.e. 0.04 m and 0.1 rad at 15 Hz.
  double max_step_m = 0.2;
  double max_step_rad = 0.5;
  // The depth must hold the alignment in every direction: the seen surfaces' normals must span
  // all three, the weakest carrying at least this share of the planar area (smallest eigenvalue
  // of the area-weighted normal scatter; see frontend/depth_odometry.cc). A corner of two walls
  // with the floor in view gives 0.1-0.3; one wall or a bare corridor 0 plus the noise's few
  // thousandths: refused.
  double min_stability = 0.03;
  // Depth noise sigma_z = noise_at_1m z^2, for the planarity of the cells (kDepthNoiseAt1m:
  // the D435i at 424x240; at 848x480 it is half, and this a looser test).
  double noise_at_1m = kDepthNoiseAt1m;
  int max_frames = 300;  // in a row (ICP drift grows with each step); then the camera is lost
  // Dead-reckoned frames before a keyframe is started where the camera is, and the keypoints
  // with depth it needs: fewer than a map's first (its pose is known), enough that the next
  // frames find min_inliers of them after matching losses.
  int frames_before_keyframe = 5;
  int min_keyframe_keypoints = 60;
  template <typename V>
  void VisitFields(V& v) {
    v("enabled", enabled);
    v("working_width_px", working_width_px);
    v("min_depth_m", min_depth_m);
    v("max_depth_m", max_depth_m);
    v("max_step_m", max_step_m);
    v("max_step_rad", max_step_rad);
    v("min_stability", min_stability);
    v("noise_at_1m", noise_at_1m);
    v("max_frames", max_frames);
    v("frames_before_keyframe", frames_before_keyframe);
    v("min_keyframe_keypoints", min_keyframe_keypoints);
  }
  std::vector<std::string> Validate() const;
};

// The gyroscope, when the frames carry inertial samples (RgbdFrame::imu; the D435i has one):
// where the features and the depth both fail, the pose is carried on by the gyro's rotation and
// the last velocity, and the map is searched around it, before a new map is started.
struct ImuOptions {
  bool enabled = true;
  // How long a lost camera is searched for around its gyro-propagated pose in the same map
  // before a new map starts there. ORB-SLAM3 keeps a visual-inertial map this way for 5 s; with
  // the gyro alone (the translation extrapolated) the prediction is good for less.
  double max_lost_s = 3.0;
  // The camera centre moves on at the last tracked velocity for this long, then is held (a
  // walker keeps a pace for seconds; a constant velocity does not last much longer).
  double max_extrapolated_s = 3.0;
  // The online gyro bias estimate averages the difference to the tracked rotation over this long.
  double bias_time_constant_s = 10.0;
  template <typename V>
  void VisitFields(V& v) {
    v("enabled", enabled);
    v("max_lost_s", max_lost_s);
    v("max_extrapolated_s", max_extrapolated_s);
    v("bias_time_constant_s", bias_time_constant_s);
  }
  std::vector<std::string> Validate() const;
};

struct TrackerOptions {
  // Virtual stereo baseline b for u_r = u - b f / z. RGB-D cameras have no right image; this
  // sets how strongly depth weighs against the pixel position (ORB-SLAM's bf / fx).
  double virtual_baseline_m = 0.075;
  // Points closer than this many baselines are "close": their depth is trusted (40 b ~ 3 m).
  double close_depth_baselines = 40.0;
  double max_depth_m = 10.0;  // depth beyond this is ignored
  // Keypoints with depth to start a map. ORB-SLAM asks 500 of 1000 on 640x480; bare site walls at
  // lower resolution give a few hundred at best, and tracking needs only min_inliers.
  int min_initial_keypoints = 150;
  int min_inliers = 30;  // to call a frame tracked
  int min_inliers_after_relocalisation = 50;
  int keyframe_max_interval_frames = 30;  // a keyframe at least this often (at ~30 Hz: 1 s)
  double keyframe_tracked_ratio = 0.75;   // of the reference keyframe's points
  int local_keyframes_max = 80;
  int relocalisation_candidates = 5;
  // Frames of failed relocalisation before a new map is started where the camera was last.
  int lost_frames_before_new_map = 5;
  // A camera lost for less than relocalisation_local_s cannot be found farther from its last
  // pose than a handheld camera moves meanwhile: (speed x time + 0.3 m, turn rate x time +
  // 0.3 rad). A relocalisation beyond that is perceptual aliasing (the next room of a
  // repetitive site looks the same) and is refused. Longer losses may relocalise anywhere.
  double relocalisation_max_speed_m_s = 1.5;
  double relocalisation_max_turn_rad_s = 3.0;
  double relocalisation_local_s = 5.0;
  DeadReckoningOptions dead_reckoning;
  ImuOptions imu;
  template <typename V>
  void VisitFields(V& v) {
    v("virtual_baseline_m", virtual_baseline_m);
    v("close_depth_baselines", close_depth_baselines);
    v("max_depth_m", max_depth_m);
    v("min_initial_keypoints", min_initial_keypoints);
    v("min_inliers", min_inliers);
    v("min_inliers_after_relocalisation", min_inliers_after_relocalisation);
    v("keyframe_max_interval_frames", keyframe_max_interval_frames);
    v("keyframe_tracked_ratio", keyframe_tracked_ratio);
    v("local_keyframes_max", local_keyframes_max);
    v("relocalisation_candidates", relocalisation_candidates);
    v("lost_frames_before_new_map", lost_frames_before_new_map);
    v("relocalisation_max_speed_m_s", relocalisation_max_speed_m_s);
    v("relocalisation_max_turn_rad_s", relocalisation_max_turn_rad_s);
    v("relocalisation_local_s", relocalisation_local_s);
    v.Section("dead_reckoning", dead_reckoning);
    v.Section("imu", imu);
  }
  std::vector<std::string> Validate() const;
};

struct MappingOptions {
  int local_ba_window = 10;     // covisible keyframes optimised with the new one
  int local_ba_max_fixed = 20;  // keyframes that see the window's points, held fixed
  int local_ba_iterations = 5;  // with the robust kernel, then again without outliers
  int local_ba_refine_iterations = 10;
  int triangulation_neighbours = 10;
  double keyframe_redundancy = 0.9;  // culled when this share of its points is seen 3+ times
  bool cull_keyframes = true;
  template <typename V>
  void VisitFields(V& v) {
    v("local_ba_window", local_ba_window);
    v("local_ba_max_fixed", local_ba_max_fixed);
    v("local_ba_iterations", local_ba_iterations);
    v("local_ba_refine_iterations", local_ba_refine_iterations);
    v("triangulation_neighbours", triangulation_neighbours);
    v("keyframe_redundancy", keyframe_redundancy);
    v("cull_keyframes", cull_keyframes);
  }
  std::vector<std::string> Validate() const;
};

// Loop closure in the current map (slam/src/loop/loop_closer.h): each new keyframe, after local
// mapping, is looked up in a place database; a candidate that is not covisible with it, is older
// than min_age_s and stays consistent over `consistency` keyframes in a row is verified by 3-D to
// 3-D RANSAC on the keypoints' depth, then the map is corrected by a pose graph.
struct LoopOptions {
  bool enabled = true;
  int max_candidates = 5;   // of the place database per keyframe
  int min_votes = 15;       // query descriptors matched in a candidate, at least
  double min_age_s = 20.0;  // candidates at least this much older than the keyframe
  // Keyframes in a row whose candidates (or their covisible keyframes) agree.
  int consistency = 3;
  // The check in two stages. The two keyframes' descriptor matches with depth on both sides
  // (at least min_matches) give a motion hypothesis by 3-D to 3-D RANSAC (at least
  // min_hypothesis_inliers inliers); the candidate's neighbourhood's points, projected into
  // the current keyframe by it and matched within guided_radius_px (at their scale), must
  // then hold min_inliers inliers of the RANSAC run again on them. Where keypoints are few
  // (where maps are lost, and found again) two keyframes of one place share 10-40 matches with
  // depth, too few for a one-stage check of 40. Loops and merges have their own hypothesis
  // thresholds; the strict loop hypothesis (40 and 40) kept repetitive sites' look-alikes out
  // but lost more true loops and gave a worse mean trajectory (docs/decisions/0007).
  int min_matches = 20;
  int min_hypothesis_inliers = 12;
  int merge_min_matches = 20;
  int merge_min_hypothesis_inliers = 12;
  double guided_radius_px = 10.0;
  int min_inliers = 40;
  double chi2_threshold = 11.34;               // its inlier bound (3 degrees of freedom, 99 %)
  double depth_noise_at_1m = kDepthNoiseAt1m;  // sigma_z = noise z^2
  // The correction the loop asks of the keyframe must look like drift, not like a jump to a
  // look-alike place: at most max_drift_ratio of the path walked since the candidate plus
  // drift_slack_m, plus what each loss on the way left unknown (the propagation bound of the
  // keyframes started after one), and max_drift_deg_per_m of it plus drift_slack_deg in
  // rotation. The orb mode's yaw drifts up to ~1.5 degrees a metre in the offices, while a
  // look-alike room is metres away (docs/decisions/0006-loop-closure.md).
  double max_drift_ratio = 0.1;
  double drift_slack_m = 0.3;
  double max_drift_deg_per_m = 2.0;
  double drift_slack_deg = 5.0;
  // The drift bound's allowance for the losses on the way (above); off: path and slack alone
  // (docs/decisions/0010-losses-and-the-drift-bound.md).
  bool drift_bound_counts_gaps = true;
  // Covisibility edges of the pose graph: keyframe pairs sharing at least this many points.
  int min_covisibility_edge = 100;
  int pose_graph_iterations = 20;
  // Merging maps: after a loss the older maps stay in a place database of their own, and a
  // keyframe of the current map that recognises one of their places (consistently, verified
  // as a loop is) takes that whole map into the current one, moved by the verified motion, and
  // fuses the points across the weld. The motion must look like drift too: bounded as a loop's,
  // over the path walked since the older keyframe, plus each gap's reach between the maps
  // (Result::map_reach_m; no bound on translation after a gap the gyro did not carry).
  bool merge_maps = true;
  std::uint64_t seed = 1;  // of the RANSAC
  template <typename V>
  void VisitFields(V& v) {
    v("enabled", enabled);
    v("max_candidates", max_candidates);
    v("min_votes", min_votes);
    v("min_age_s", min_age_s);
    v("consistency", consistency);
    v("min_matches", min_matches);
    v("min_hypothesis_inliers", min_hypothesis_inliers);
    v("merge_min_matches", merge_min_matches);
    v("merge_min_hypothesis_inliers", merge_min_hypothesis_inliers);
    v("guided_radius_px", guided_radius_px);
    v("min_inliers", min_inliers);
    v("chi2_threshold", chi2_threshold);
    v("depth_noise_at_1m", depth_noise_at_1m);
    v("max_drift_ratio", max_drift_ratio);
    v("drift_slack_m", drift_slack_m);
    v("max_drift_deg_per_m", max_drift_deg_per_m);
    v("drift_slack_deg", drift_slack_deg);
    v("drift_bound_counts_gaps", drift_bound_counts_gaps);
    v("min_covisibility_edge", min_covisibility_edge);
    v("pose_graph_iterations", pose_graph_iterations);
    v("merge_maps", merge_maps);
    v("seed", seed);
  }
  std::vector<std::string> Validate() const;
};

// Where the map's up comes from when the caller gives no attitude (SetInitialPose). Frames that
// bring IMU samples: the accelerometer's mean specific force over a window before the first map
// (the frames wait for it, kNotInitialised), refined by the level surfaces in view near it.
// Frames without: the level surfaces in the depth (the floor, a table top) of the frames before
// the map starts. The level surfaces only for the modes that need them (walls are vertical,
// the floor level); without either the camera is taken as held upright.
struct GravityOptions {
  bool from_accelerometer = true;
  // Of the latest accelerometer signal averaged: the white noise's share falls as 1/sqrt(window)
  // (0.01 deg at 1 s for the BMI055), while a camera that moves adds its mean acceleration and
  // the gyro's bias turns the older samples (~0.5 deg at 1 deg/s); a second of a still start.
  double accelerometer_window_s = 1.0;
  // Level surfaces refine the accelerometer's up within this angle of it: the BMI055's typical
  // zero-g offset (70 mg per axis, one sigma) tilts up by 4 deg per horizontal axis, ~12 deg
  // at three sigma of the two together.
  double max_accelerometer_error_deg = 15.0;
  bool from_level_surfaces = true;
  // Of the camera from upright, without an accelerometer: a handheld camera is held roughly level.
  double max_tilt_deg = 35.0;
  double min_drop_m = 0.3;               // a surface counts only this far below the camera
  double max_spread_deg = 5.0;           // cells this close to the mean normal count as level
  int min_cells = 12;                    // 16x16-pixel planar cells on level surfaces needed
  double noise_at_1m = kDepthNoiseAt1m;  // depth noise sigma_z = noise_at_1m z^2, for the cells' planarity
  // After the start, only the walls (vertical, in the walls modes) keep the map's up from
  // drifting; with this, every keyframe's level surfaces in view (the floor, table tops) are
  // held as a measurement of its up in the local bundle adjustment, the structural optimisation
  // and the loop closer's pose graph, and the map's start takes its up from them too.
  bool level_keyframes = false;
  // A keyframe's level surfaces within this angle of the up its tracked pose gives: the tilt a
  // gyro's 1 deg/s bias leaves after seconds lost, and no slope steeper than a ramp's.
  double level_max_deg = 20.0;
  // The least sigma (per axis) of a keyframe's up: floor slabs are level to ~0.1 deg (5 mm over
  // 3 m), and the cells' mean leaves the depth's structured error.
  double level_sigma_floor_deg = 0.5;
  template <typename V>
  void VisitFields(V& v) {
    v("from_accelerometer", from_accelerometer);
    v("accelerometer_window_s", accelerometer_window_s);
    v("max_accelerometer_error_deg", max_accelerometer_error_deg);
    v("from_level_surfaces", from_level_surfaces);
    v("max_tilt_deg", max_tilt_deg);
    v("min_drop_m", min_drop_m);
    v("max_spread_deg", max_spread_deg);
    v("min_cells", min_cells);
    v("noise_at_1m", noise_at_1m);
    v("level_keyframes", level_keyframes);
    v("level_max_deg", level_max_deg);
    v("level_sigma_floor_deg", level_sigma_floor_deg);
  }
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
  BimOptions bim;      // enabled (with walls): the bim mode
  GravityOptions gravity;
  LoopOptions loop;
  template <typename V>
  void VisitFields(V& v) {
    v("threaded", threaded);
    v.Section("extractor", extractor);
    v.Section("tracker", tracker);
    v.Section("mapping", mapping);
    v.Section("walls", walls);
    v.Section("bim", bim);
    v.Section("gravity", gravity);
    v.Section("loop", loop);
  }
  std::vector<std::string> Validate() const;
  // The depth sensor's noise, k in sigma_z = k z^2 (k = disparity sigma / (f b) for a stereo
  // camera, f of its depth imager), into every part that models it: the dead reckoning, the wall
  // segmenter and detector, gravity from depth, and the loop closer's geometric check.
  void SetDepthNoise(double noise_at_1m);
};

}  // namespace bimslam::slam
