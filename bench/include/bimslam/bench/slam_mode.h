// The SLAM core run as the benchmark runs a peer: frames in, poses out, plus what only the SLAM
// has (the map, its final refined trajectory, per-stage timings).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bimslam/bench/peers.h"
#include "bimslam/slam/options.h"
#include "bimslam/slam/system.h"

namespace bimslam::bench {

class SlamMode : public Peer {
 public:
  SlamMode(std::string mode, const slam::SystemOptions& options, const CameraModel& camera);
  std::string name() const override { return mode_; }
  const slam::SystemOptions& options() const { return options_; }
  std::optional<Pose> Track(const RgbdFrame& frame) override;
  void SetGravity(const Eigen::Vector3d& up_c) override;
  void SetBimPrior(const bim::Model& prior) { system_->SetBimPrior(prior); }
  // The tracked frames' poses in the BIM frame (T_bim_map * T_map_c), after Finish, when the
  // bim mode aligned; empty otherwise.
  StampedTrajectory BimFrameTrajectory() const;
  void Finish(const Pose& anchor, StampedTrajectory* estimate) override;

  // After Finish: everything the system returned (in the SLAM's own world frame).
  const std::optional<slam::Result>& result() const { return result_; }
  // After Finish: the map points in the frame of the estimate Finish gave (anchor * the first
  // tracked camera's frame); empty when nothing was tracked.
  std::vector<Eigen::Vector3d> MapPoints(const Pose& anchor) const;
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
};

}  // namespace bimslam::bench
