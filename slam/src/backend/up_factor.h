// A keyframe's measured up (the level surfaces in its depth) against the map's: the world's e_z
// seen from the keyframe's pose, R_c_w e_z, should point along the measured up_c. The error is
// that direction's two components across up_c (the sines of the tilt about two axes
// perpendicular to it), over sigma; for Ceres with automatic differentiation, on the pose's
// quaternion (x, y, z, w; ceres::EigenQuaternionManifold) alone.
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace bimslam::slam {

// The Huber kernel's threshold on the whitened error: a slope taken for a level surface pulls
// linearly, not quadratically.
constexpr double kUpHuber = 2.0;

struct UpResidual {
  UpResidual(const Eigen::Vector3d& up_c, double sigma_rad) : inv_sigma_(1.0 / sigma_rad) {
    const Eigen::Vector3d up = up_c.normalized();
    // Any axis not along up, made orthogonal to it.
    const Eigen::Vector3d seed = std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    across_[0] = up.cross(seed).normalized();
    across_[1] = up.cross(across_[0]);
  }

  template <typename T>
  bool operator()(const T* q_c_w, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(q_c_w);
    const Eigen::Matrix<T, 3, 1> up_c = q * Eigen::Matrix<T, 3, 1>(T(0), T(0), T(1));
    residual[0] = across_[0].cast<T>().dot(up_c) * T(inv_sigma_);
    residual[1] = across_[1].cast<T>().dot(up_c) * T(inv_sigma_);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& up_c, double sigma_rad) {
    return new ceres::AutoDiffCostFunction<UpResidual, 2, 4>(new UpResidual(up_c, sigma_rad));
  }

 private:
  Eigen::Vector3d across_[2];
  double inv_sigma_;
};

}  // namespace bimslam::slam
