// One inertial measurement, in the IMU's own frame.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace bimslam {

struct ImuSample {
  std::int64_t t_ns = 0;
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();  // specific force, m/s^2
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();   // angular rate, rad/s
};

}  // namespace bimslam
