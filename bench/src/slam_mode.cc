#include "bimslam/bench/slam_mode.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <stdexcept>

#include "bimslam/core/input_error.h"

namespace bimslam::bench {

std::vector<std::string> DenseCloudOptions::Validate() const {
  std::vector<std::string> problems;
  if (pixel_stride < 1) problems.push_back("pixel_stride must be at least 1");
  if (!(max_depth_m > 0.0)) problems.push_back("max_depth_m must be positive");
  if (max_points < 1) problems.push_back("max_points must be at least 1");
  return problems;
}

KeyframeDepthCloud::KeyframeDepthCloud(const CameraModel& camera, const DenseCloudOptions& options)
    : camera_(camera), options_(options) {
  if (const auto problems = options.Validate(); !problems.empty()) throw InputError("", problems.front(), 0, "dense");
}

void KeyframeDepthCloud::Keep(const RgbdFrame& frame) {
  if (frame.depth.empty()) return;
  std::vector<Eigen::Vector3f>& cloud = clouds_[frame.t_ns];
  points_ -= cloud.size();
  cloud.clear();
  const int stride = options_.pixel_stride;
  size_t valid = 0;
  for (int v = stride / 2; v < frame.depth.height(); v += stride) {
    for (int u = stride / 2; u < frame.depth.width(); u += stride) {
      const float z = frame.depth(u, v);
      if (!(std::isfinite(z) && z > 0.f && z <= options_.max_depth_m)) continue;
      if (valid++ % keep_every_ != 0) continue;
      cloud.push_back(camera_.Unproject(Eigen::Vector2d(u, v), z).cast<float>());
    }
  }
  points_ += cloud.size();
  while (points_ > options_.max_points) {
    points_ = 0;
    for (auto& [t_ns, c] : clouds_) {
      for (size_t i = 0; 2 * i < c.size(); ++i) c[i] = c[2 * i];
      c.resize((c.size() + 1) / 2);
      c.shrink_to_fit();
      points_ += c.size();
    }
    keep_every_ *= 2;
  }
}

std::vector<Eigen::Vector3d> KeyframeDepthCloud::Placed(const std::vector<slam::FramePose>& keyframes,
                                                        const Pose& T_out_w) const {
  std::vector<Eigen::Vector3d> points;
  for (const slam::FramePose& kf : keyframes) {
    const auto it = clouds_.find(kf.t_ns);
    if (it == clouds_.end()) continue;
    const Pose T_out_c = T_out_w * kf.T_w_c;
    for (const Eigen::Vector3f& p : it->second) points.push_back(T_out_c * p.cast<double>());
  }
  return points;
}

size_t KeyframeDepthCloud::PlacedKeyframes(const std::vector<slam::FramePose>& keyframes) const {
  size_t n = 0;
  for (const slam::FramePose& kf : keyframes) n += clouds_.count(kf.t_ns);
  return n;
}

SlamMode::SlamMode(std::string mode, const slam::SystemOptions& options, const CameraModel& camera,
                   const DenseCloudOptions& dense)
    : mode_(std::move(mode)), options_(options), dense_(camera, dense) {
  try {
    system_ = std::make_unique<slam::System>(options, camera);
  } catch (const std::invalid_argument& e) {
    throw InputError("", e.what(), 0, "slam");
  }
}

std::optional<Pose> SlamMode::Track(const RgbdFrame& frame) {
  const slam::FrameReport report = system_->Track(frame);
  if (report.keyframe) dense_.Keep(frame);
  reports_.push_back(report);
  if (!slam::HasPose(report.status)) return std::nullopt;
  if (!T_c0_slam_) T_c0_slam_ = report.T_w_c.Inverse();
  return *T_c0_slam_ * report.T_w_c;
}

void SlamMode::SetGravity(const Eigen::Vector3d& up_c) { system_->SetInitialPose(slam::UprightPose(up_c)); }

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

std::optional<Pose> SlamMode::EstimateFromSlamWorld(const Pose& anchor) const {
  if (!result_ || !T_c0_slam_) return std::nullopt;
  return anchor * *T_c0_slam_;
}

std::vector<Eigen::Vector3d> SlamMode::DenseCloud(const Pose& anchor) const {
  const std::optional<Pose> T = EstimateFromSlamWorld(anchor);
  if (!T) return {};
  return dense_.Placed(result_->keyframes, *T);
}

size_t SlamMode::DenseKeyframes() const { return result_ ? dense_.PlacedKeyframes(result_->keyframes) : 0; }

StampedTrajectory SlamMode::BimFrameTrajectory(bool own_only) const {
  StampedTrajectory out;
  if (!result_ || !result_->bim) return out;
  std::map<int, std::optional<Pose>> T_bim_map;  // per map index
  for (const slam::FramePose& f : result_->frames) {
    if (!slam::HasPose(f.status)) continue;
    auto it = T_bim_map.find(f.map);
    if (it == T_bim_map.end()) it = T_bim_map.emplace(f.map, slam::BimFrameOfMap(*result_->bim, f.map, own_only)).first;
    if (it->second) out.push_back(StampedPose{f.t_ns, *it->second * f.T_w_c});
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
