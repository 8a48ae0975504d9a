// How a walk and its views compare with real handheld recordings: the statistics that decide
// whether a simulated sequence is as hard as a real one, measured by the same code on simulated
// and real frames.
//
// - Motion, from the ground-truth poses: angular rate and speed over fixed windows.
// - View, from each depth image: the distance to the surface the camera faces (the median depth
//   of the image's central patch) and the share of the whole image that its largest plane fills
//   (OpenCV's RgbdPlane segmentation of the back-projected depth).
// - Texture, from each colour image: ORB keypoints per frame at the SLAM's extractor settings,
//   and the share of them that lie on vertical planes (walls, cabinets, partitions; found in the
//   depth as for the view, with up from the ground truth).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bimslam/core/camera_model.h"
#include "bimslam/core/rgbd_frame.h"
#include "bimslam/core/trajectory_io.h"
#include "bimslam/sim/frame_source.h"
#include "bimslam/slam/options.h"

namespace bimslam::bench {

struct WalkStatsOptions {
  double window_s = 0.5;  // angular rate and speed over windows of this length (motion capture jitter averages out)
  double patch_fraction = 0.2;           // the central patch: this share of the width and the height
  double min_patch_valid = 0.3;          // a patch with fewer valid depths has no facing distance
  double fill_threshold = 0.8;           // a frame is "filled" when one plane covers more than this
  double plane_threshold_m = 0.02;       // RgbdPlane's fit threshold at 1 m (grows as z^2 with its error model)
  double sensor_error_a = 0.0075;        // RgbdPlane's quadratic depth error, sigma = a z^2 (m^-1)
  int plane_blocks_across = 16;          // RgbdPlane's block: the image width over this
  double vertical_tolerance_deg = 15.0;  // a plane is vertical when its normal is this close to level
  std::vector<std::string> Validate() const;
};

// One frame's view and texture figures.
struct ViewStats {
  std::int64_t t_ns = 0;
  std::optional<double> facing_distance_m;  // none: too little valid depth in the central patch
  double largest_plane_share = 0.0;         // of every pixel of the image
  size_t keypoints = 0;
  std::optional<double> vertical_keypoint_share;  // none: no up known, or no keypoints
};

// Distribution summary: quantiles by linear interpolation (as numpy's default).
struct Distribution {
  size_t n = 0;
  double mean = 0.0, p10 = 0.0, median = 0.0, p90 = 0.0;
  static Distribution Of(std::vector<double> values);
};

struct WalkStats {
  std::string name;
  Distribution angular_rate_deg_s, speed_m_s;
  Distribution facing_distance_m, largest_plane_share, keypoints, vertical_keypoint_share;
  size_t frames = 0;                // frames measured for view and texture
  double filled_frame_share = 0.0;  // frames whose largest plane covers > fill_threshold
  std::vector<ViewStats> views;     // per measured frame, in time order
};

// Angular rate (deg/s) and speed (m/s) over consecutive windows of window_s: from each window's
// first pose to the first pose at least window_s later. Poses must be in time order.
void MotionRates(const StampedTrajectory& poses, double window_s, std::vector<double>* angular_rate_deg_s,
                 std::vector<double>* speed_m_s);

// A frame's view and texture figures. up_c: the world's up in the camera frame, when known.
class ViewMeter {
 public:
  ViewMeter(const CameraModel& camera, const WalkStatsOptions& options, const slam::ExtractorOptions& orb);
  ~ViewMeter();
  ViewMeter(const ViewMeter&) = delete;
  ViewMeter& operator=(const ViewMeter&) = delete;
  ViewStats Measure(const RgbdFrame& frame, const std::optional<Eigen::Vector3d>& up_c) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Collects frames and poses into WalkStats.
class WalkStatsCollector {
 public:
  explicit WalkStatsCollector(std::string name, WalkStatsOptions options = {})
      : name_(std::move(name)), options_(options) {}
  void AddView(const ViewStats& v) { views_.push_back(v); }
  void SetPoses(StampedTrajectory poses) { poses_ = std::move(poses); }
  WalkStats Finish() const;

 private:
  std::string name_;
  WalkStatsOptions options_;
  std::vector<ViewStats> views_;
  StampedTrajectory poses_;
};

// A recording's figures: view and texture on every `every`-th frame of the source, up from its
// ground truth (z up, as TUM's motion capture and the simulator give it); motion from `poses`
// (the recording's whole ground-truth file; the source's own poses when empty).
WalkStats MeasureSource(const std::string& name, sim::FrameSource& source, size_t every, const StampedTrajectory& poses,
                        const WalkStatsOptions& options, const slam::ExtractorOptions& orb);

// Tables: one column per source, one row per figure.
std::string WalkStatsMarkdown(const std::vector<WalkStats>& stats);
std::string WalkStatsJson(const std::vector<WalkStats>& stats);
// One line per measured frame: t_s,facing_distance_m,largest_plane_share,keypoints,vertical_keypoint_share.
std::string WalkFramesCsv(const WalkStats& stats);

}  // namespace bimslam::bench
