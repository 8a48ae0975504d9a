#include "frontend/accelerometer_up.h"

#include <algorithm>
#include <cmath>

namespace bimslam::slam {
namespace {

// The rotation of a body turning at rate w (its own axes) for dt seconds: x_before = R x_after.
Eigen::Quaterniond Turn(const Eigen::Vector3d& w, double dt) {
  const Eigen::Vector3d v = w * dt;
  const double angle = v.norm();
  if (angle < 1e-12) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, v / angle));
}

}  // namespace

AccelerometerUp::AccelerometerUp(double window_s)
    : window_ns_(static_cast<std::int64_t>(std::llround(window_s * 1e9))) {}

void AccelerometerUp::Add(const std::vector<ImuSample>& samples) {
  for (const ImuSample& s : samples) {
    if (!kept_.empty() && s.t_ns <= last_.t_ns) continue;
    // The rate held from each sample to the next, as the tracker's gyro integration does.
    if (!kept_.empty()) q_ref_last_ = (q_ref_last_ * Turn(last_.gyro, (s.t_ns - last_.t_ns) * 1e-9)).normalized();
    kept_.push_back({s.t_ns, q_ref_last_ * s.accel});
    last_ = s;
    // Keep the fewest samples that still span the window.
    while (kept_.size() > 2 && kept_.back().t_ns - kept_[1].t_ns >= window_ns_) kept_.pop_front();
  }
}

std::optional<std::int64_t> AccelerometerUp::last_sample_ns() const {
  if (kept_.empty()) return std::nullopt;
  return last_.t_ns;
}

bool AccelerometerUp::Covered() const { return !kept_.empty() && kept_.back().t_ns - kept_.front().t_ns >= window_ns_; }

std::optional<Eigen::Vector3d> AccelerometerUp::UpAt(std::int64_t t_ns) const {
  if (kept_.empty()) return std::nullopt;
  Eigen::Vector3d sum_ref = Eigen::Vector3d::Zero();
  for (const Kept& k : kept_) sum_ref += k.accel_ref;
  // Well below the 1 g a camera at rest reads: the samples cancel out and give no direction.
  constexpr double kMinMeanForce = 1.0;  // m/s^2
  if (!(sum_ref.norm() >= kMinMeanForce * static_cast<double>(kept_.size()))) return std::nullopt;
  const double dt = std::max<std::int64_t>(0, t_ns - last_.t_ns) * 1e-9;
  const Eigen::Quaterniond q_ref_now = q_ref_last_ * Turn(last_.gyro, dt);
  return (q_ref_now.conjugate() * sum_ref).normalized();
}

}  // namespace bimslam::slam
