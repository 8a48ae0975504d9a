// Reprojection residuals of the point map, for Ceres with automatic differentiation.
// Poses are T_c_w as an Eigen quaternion (x, y, z, w; ceres::EigenQuaternionManifold) and a
// translation. Residuals are whitened by the keypoint's pyramid-level sigma.
#pragma once

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace bimslam::slam {

struct PinholeIntrinsics {
  double fx, fy, cx, cy;
  double baseline_fx;  // b * fx of the virtual right camera
};

// (u, v, u_r) of a point seen with depth: u_r = u - b f / z.
struct StereoReprojection {
  StereoReprojection(const Eigen::Vector3d& observed, const PinholeIntrinsics& k, double inv_sigma)
      : observed_(observed), k_(k), inv_sigma_(inv_sigma) {}

  template <typename T>
  bool operator()(const T* q_c_w, const T* t_c_w, const T* p_w, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(q_c_w);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t(t_c_w), p(p_w);
    const Eigen::Matrix<T, 3, 1> p_c = q * p + t;
    const T inv_z = T(1.0) / p_c.z();
    const T u = T(k_.fx) * p_c.x() * inv_z + T(k_.cx);
    const T v = T(k_.fy) * p_c.y() * inv_z + T(k_.cy);
    residual[0] = (T(observed_.x()) - u) * T(inv_sigma_);
    residual[1] = (T(observed_.y()) - v) * T(inv_sigma_);
    residual[2] = (T(observed_.z()) - (u - T(k_.baseline_fx) * inv_z)) * T(inv_sigma_);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& observed, const PinholeIntrinsics& k, double inv_sigma) {
    return new ceres::AutoDiffCostFunction<StereoReprojection, 3, 4, 3, 3>(
        new StereoReprojection(observed, k, inv_sigma));
  }

 private:
  Eigen::Vector3d observed_;
  PinholeIntrinsics k_;
  double inv_sigma_;
};

// (u, v) of a point seen without depth.
struct MonoReprojection {
  MonoReprojection(const Eigen::Vector2d& observed, const PinholeIntrinsics& k, double inv_sigma)
      : observed_(observed), k_(k), inv_sigma_(inv_sigma) {}

  template <typename T>
  bool operator()(const T* q_c_w, const T* t_c_w, const T* p_w, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(q_c_w);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t(t_c_w), p(p_w);
    const Eigen::Matrix<T, 3, 1> p_c = q * p + t;
    const T inv_z = T(1.0) / p_c.z();
    residual[0] = (T(observed_.x()) - (T(k_.fx) * p_c.x() * inv_z + T(k_.cx))) * T(inv_sigma_);
    residual[1] = (T(observed_.y()) - (T(k_.fy) * p_c.y() * inv_z + T(k_.cy))) * T(inv_sigma_);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed, const PinholeIntrinsics& k, double inv_sigma) {
    return new ceres::AutoDiffCostFunction<MonoReprojection, 2, 4, 3, 3>(new MonoReprojection(observed, k, inv_sigma));
  }

 private:
  Eigen::Vector2d observed_;
  PinholeIntrinsics k_;
  double inv_sigma_;
};

// A residual with the map point held fixed (pose-only optimisation).
template <typename Residual, int kResiduals>
struct FixedPoint {
  FixedPoint(const Residual& residual, const Eigen::Vector3d& p_w) : residual_(residual), p_w_(p_w) {}

  template <typename T>
  bool operator()(const T* q_c_w, const T* t_c_w, T* out) const {
    const Eigen::Matrix<T, 3, 1> p = p_w_.cast<T>();
    return residual_(q_c_w, t_c_w, p.data(), out);
  }

  static ceres::CostFunction* Create(const Residual& residual, const Eigen::Vector3d& p_w) {
    return new ceres::AutoDiffCostFunction<FixedPoint, kResiduals, 4, 3>(new FixedPoint(residual, p_w));
  }

 private:
  Residual residual_;
  Eigen::Vector3d p_w_;
};

// chi-square 95 % quantiles for 2 and 3 degrees of freedom: the outlier gates.
inline constexpr double kChi2Mono = 5.991;
inline constexpr double kChi2Stereo = 7.815;

}  // namespace bimslam::slam
