#include "frontend/gyro.h"

#include <Eigen/Geometry>
#include <algorithm>

namespace bimslam::slam {
namespace {

Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

}  // namespace

std::optional<Eigen::Matrix3d> GyroIntegrator::Step(const std::vector<ImuSample>& samples, std::int64_t t_ns,
                                                    double max_gap_s) {
  const bool first = !have_frame_;
  const std::int64_t from = last_frame_ns_;
  have_frame_ = true;
  last_frame_ns_ = t_ns;
  // Samples at or before the previous frame only update the rate in force there.
  size_t i = 0;
  if (!first) {
    for (; i < samples.size() && samples[i].t_ns <= from; ++i) {
      rate_ = samples[i];
      have_rate_ = true;
    }
  }
  if (first || !have_rate_) {
    for (const ImuSample& s : samples) {
      if (s.t_ns > t_ns) break;
      rate_ = s;
      have_rate_ = true;
    }
    return std::nullopt;
  }
  const std::int64_t max_gap_ns = static_cast<std::int64_t>(max_gap_s * 1e9);
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  std::int64_t t = from;
  bool covered = true;
  for (;; ++i) {
    const bool end = i == samples.size() || samples[i].t_ns >= t_ns;
    const std::int64_t until = end ? t_ns : samples[i].t_ns;
    if (until - rate_.t_ns > max_gap_ns) covered = false;  // no sample for too long
    R = R * ExpSO3((rate_.gyro - bias_) * ((until - t) * 1e-9));
    t = until;
    if (end) break;
    rate_ = samples[i];
  }
  // The rate in force at this frame, for the next step: the latest sample not after it.
  for (; i < samples.size() && samples[i].t_ns <= t_ns; ++i) rate_ = samples[i];
  if (!covered) return std::nullopt;
  return R;
}

void GyroIntegrator::Observe(const Eigen::Matrix3d& R_prev_cur_measured, const Eigen::Matrix3d& R_prev_cur_gyro,
                             double dt, double max_rate) {
  if (!(dt > 0.0)) return;
  // R_gyro = Exp((w + b_true - b) dt) and R_measured = Exp(w dt): to first order,
  // Log(R_measured^T R_gyro) = (b_true - b) dt.
  const Eigen::Vector3d error_rate = LogSO3(R_prev_cur_measured.transpose() * R_prev_cur_gyro) / dt;
  if (!(error_rate.norm() <= max_rate)) return;
  const double gain = std::min(1.0, dt / bias_tau_s_);
  bias_ += gain * error_rate;
}

}  // namespace bimslam::slam
