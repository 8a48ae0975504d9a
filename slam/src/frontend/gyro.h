// The camera's rotation between frames from the D435i's gyroscope, for the stretches where
// neither the features nor the depth hold the pose. Over a gap of seconds a MEMS gyro's
// rotation is good to a fraction of a degree (BMI055: white noise 0.014 deg/s/sqrt(Hz), a
// bias of ~0.1-0.5 deg/s uncalibrated), where a camera held still in the model loses every
// degree turned meanwhile. The bias is estimated online against the tracked rotation.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "bimslam/core/imu_sample.h"

namespace bimslam::slam {

class GyroIntegrator {
 public:
  // bias_time_constant_s: how long the online bias estimate averages over.
  explicit GyroIntegrator(double bias_time_constant_s) : bias_tau_s_(bias_time_constant_s) {}

  // The samples that came with the frame at t_ns (those after the previous frame's time, in
  // the camera's axes). Returns R_prev_cur, the camera's rotation from the previous frame to
  // this one (x_prev = R_prev_cur x_cur), the rate held piecewise constant from each sample to
  // the next and the bias estimate removed; nullopt for the first frame and when the samples
  // do not cover the interval (a gap longer than max_gap_s without a sample).
  std::optional<Eigen::Matrix3d> Step(const std::vector<ImuSample>& samples, std::int64_t t_ns,
                                      double max_gap_s = 0.05);

  // The tracking measured R_prev_cur_measured over dt seconds where the gyro gave
  // R_prev_cur_gyro (from Step): the difference, as a rate, refines the bias. Differences
  // beyond max_rate (rad/s) are a tracking error, not bias, and are ignored.
  void Observe(const Eigen::Matrix3d& R_prev_cur_measured, const Eigen::Matrix3d& R_prev_cur_gyro, double dt,
               double max_rate = 0.05);

  const Eigen::Vector3d& bias() const { return bias_; }

 private:
  double bias_tau_s_;
  Eigen::Vector3d bias_ = Eigen::Vector3d::Zero();
  // The latest sample at or before the previous frame: the rate in force there.
  ImuSample rate_;
  bool have_rate_ = false;
  std::int64_t last_frame_ns_ = 0;
  bool have_frame_ = false;
};

}  // namespace bimslam::slam
