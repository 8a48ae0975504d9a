#include "bimslam/bench/slam_mode.h"

#include <cstdio>
#include <stdexcept>

#include "bimslam/core/input_error.h"

namespace bimslam::bench {

SlamMode::SlamMode(std::string mode, const slam::SystemOptions& options, const CameraModel& camera)
    : mode_(std::move(mode)), options_(options) {
  try {
    system_ = std::make_unique<slam::System>(options, camera);
  } catch (const std::invalid_argument& e) {
    throw InputError("", e.what(), 0, "slam");
  }
}

std::optional<Pose> SlamMode::Track(const RgbdFrame& frame) {
  const slam::FrameReport report = system_->Track(frame);
  reports_.push_back(report);
  if (!slam::HasPose(report.status)) return std::nullopt;
  if (!T_c0_slam_) T_c0_slam_ = report.T_w_c.Inverse();
  return *T_c0_slam_ * report.T_w_c;
}

void SlamMode::SetGravity(const Eigen::Vector3d& up_c) {
  // World z up; world x the camera's forward direction made horizontal.
  const Eigen::Vector3d up = up_c.normalized();
  Eigen::Vector3d forward = Eigen::Vector3d::UnitZ() - up.z() * up;
  if (forward.norm() < 1e-6) forward = Eigen::Vector3d::UnitX() - up.x() * up;  // looking straight up or down
  forward.normalize();
  Eigen::Matrix3d R_w_c;
  R_w_c.row(0) = forward.transpose();
  R_w_c.row(1) = up.cross(forward).transpose();
  R_w_c.row(2) = up.transpose();
  system_->SetInitialPose(Pose(R_w_c, Eigen::Vector3d::Zero()));
}

void SlamMode::Finish(const Pose& anchor, StampedTrajectory* estimate) {
  result_ = system_->Finish();
  estimate->clear();
  if (!T_c0_slam_) return;  // never tracked
  for (const slam::FramePose& f : result_->frames) {
    if (slam::HasPose(f.status)) estimate->push_back(StampedPose{f.t_ns, anchor * *T_c0_slam_ * f.T_w_c});
  }
}

std::vector<Eigen::Vector3d> SlamMode::MapPoints(const Pose& anchor) const {
  std::vector<Eigen::Vector3d> points;
  if (!result_ || !T_c0_slam_) return points;
  const Pose T = anchor * *T_c0_slam_;
  points.reserve(result_->map_points_w.size());
  for (const Eigen::Vector3d& p : result_->map_points_w) points.push_back(T * p);
  return points;
}

StampedTrajectory SlamMode::BimFrameTrajectory() const {
  StampedTrajectory out;
  if (!result_ || !result_->bim || !result_->bim->aligned) return out;
  const Pose T_bim_map = result_->bim->alignment.T_map_bim.Inverse();
  for (const slam::FramePose& f : result_->frames) {
    if (slam::HasPose(f.status)) out.push_back(StampedPose{f.t_ns, T_bim_map * f.T_w_c});
  }
  return out;
}

std::string SlamMode::ReportsCsv() const {
  std::string csv = "t_s,status,keypoints,inliers,planes,plane_inliers,keyframe,extract_ms,track_ms\n";
  char line[160];
  for (const slam::FrameReport& r : reports_) {
    std::snprintf(line, sizeof line, "%.6f,%s,%d,%d,%d,%d,%d,%.3f,%.3f\n", r.t_ns * 1e-9, slam::ToString(r.status),
                  r.keypoints, r.inliers, r.planes, r.plane_inliers, r.keyframe ? 1 : 0, r.extract_ms, r.track_ms);
    csv += line;
  }
  return csv;
}

}  // namespace bimslam::bench
