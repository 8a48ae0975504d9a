// The SLAM core run as the benchmark runs a peer: frames in, poses out, plus what only the SLAM
// has (the map, its final refined trajectory, per-stage timings).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bimslam/bench/peers.h"
#include "bimslam/slam/options.h"
#include "bimslam/slam/system.h"

namespace bimslam::bench {

// The dense cloud the map is also scored by (issue 5: "the dense cloud from keyframe depth at
// optimised poses"): at every frame that makes a keyframe, a subsampled grid of its depth
// pixels in the camera frame; placed at the end with the keyframes' final poses. Keyframes the
// mapping culled have no final pose and are left out.
struct DenseCloudOptions {
  // Every n-th pixel in u and v: 4,800 points per 640x480 keyframe (6,360 at 848x480), about the
  // density of the 2 cm reference grid at 2 m, for a fraction of the memory of whole images.
  int pixel_stride = 8;
  // The D435i's depth noise grows as z^2 (3.8-4.2 mm at 1 m, 6-7 cm at 4 m, 14-15 cm at 6 m):
  // farther pixels would score the sensor rather than the poses; 4 m is also where the
  // profile's range dropout starts and the depth limit of the odometry peers.
  double max_depth_m = 4.0;
  // The cap on the points held (12 bytes each: 18 MB). When a new keyframe would pass it, every
  // stored cloud is thinned to every other point and later keyframes keep half as many: the
  // cloud stays spread over the whole run, deterministically.
  size_t max_points = 1'500'000;
  std::vector<std::string> Validate() const;
};

// The keyframes' depth points, kept as DenseCloudOptions says (deterministic: the same frames
// give the same points).
class KeyframeDepthCloud {
 public:
  KeyframeDepthCloud(const CameraModel& camera, const DenseCloudOptions& options);
  // The depth of the frame that made a keyframe (depth registered to `camera`).
  void Keep(const RgbdFrame& frame);
  size_t points() const { return points_; }  // held now, at most options.max_points
  size_t clouds() const { return clouds_.size(); }
  // Each kept cloud whose keyframe is among `keyframes` (final poses, T_w_c in the SLAM's
  // world), moved by T_out_w * T_w_c; the rest (culled keyframes) are left out.
  std::vector<Eigen::Vector3d> Placed(const std::vector<slam::FramePose>& keyframes, const Pose& T_out_w) const;
  size_t PlacedKeyframes(const std::vector<slam::FramePose>& keyframes) const;

 private:
  CameraModel camera_;
  DenseCloudOptions options_;
  std::map<std::int64_t, std::vector<Eigen::Vector3f>> clouds_;  // by keyframe time
  size_t points_ = 0;
  size_t keep_every_ = 1;  // of the grid's valid pixels, after thinning
};

class SlamMode : public Peer {
 public:
  SlamMode(std::string mode, const slam::SystemOptions& options, const CameraModel& camera,
           const DenseCloudOptions& dense = {});
  std::string name() const override { return mode_; }
  const slam::SystemOptions& options() const { return options_; }
  std::optional<Pose> Track(const RgbdFrame& frame) override;
  void SetGravity(const Eigen::Vector3d& up_c) override;
  void SetBimPrior(const bim::Model& prior) { system_->SetBimPrior(prior); }
  // The tracked frames' poses in the BIM frame after Finish: T_bim_map * T_map_c, each by its
  // own map's T_bim_map (slam::BimFrameOfMap; `own_only`: only maps whose own alignment was
  // confirmed). Frames of maps without one are left out: empty when nothing was confirmed.
  StampedTrajectory BimFrameTrajectory(bool own_only) const;
  void Finish(const Pose& anchor, StampedTrajectory* estimate) override;

  // After Finish: everything the system returned (in the SLAM's own world frame).
  const std::optional<slam::Result>& result() const { return result_; }
  // After Finish: the map points in the frame of the estimate Finish gave (anchor * the first
  // tracked camera's frame); empty when nothing was tracked.
  std::vector<Eigen::Vector3d> MapPoints(const Pose& anchor) const;
  // After Finish: the transform from the SLAM's world to that frame (nullopt: never tracked).
  std::optional<Pose> EstimateFromSlamWorld(const Pose& anchor) const;
  // After Finish: the keyframes' depth points at their final poses, in the same frame as
  // MapPoints; and how many keyframes gave them.
  std::vector<Eigen::Vector3d> DenseCloud(const Pose& anchor) const;
  size_t DenseKeyframes() const;
  // One report per frame, as tracked.
  const std::vector<slam::FrameReport>& reports() const { return reports_; }
  // frames.csv: t, status, keypoints, inliers, keyframe, extract and track milliseconds.
  std::string ReportsCsv() const;

 private:
  std::string mode_;
  slam::SystemOptions options_;
  std::unique_ptr<slam::System> system_;
  std::optional<slam::Result> result_;
  std::vector<slam::FrameReport> reports_;
  // The SLAM's world to the first tracked camera: poses are reported in that camera's frame,
  // as the peers report theirs.
  std::optional<Pose> T_c0_slam_;
  KeyframeDepthCloud dense_;
};

}  // namespace bimslam::bench
