// Rigid-body transforms in SE(3): the pose type every bimslam module speaks.
//
// A Pose T_a_b maps points from frame b into frame a: p_a = T_a_b * p_b. Rotation is stored as a
// unit quaternion, translation as a vector. The tangent vector is ordered [rho; phi]
// (translation part first, rotation part second), as in Sophus.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <iosfwd>

namespace bimslam {

class Pose {
 public:
  using Vector6 = Eigen::Matrix<double, 6, 1>;

  Pose() : q_(Eigen::Quaterniond::Identity()), t_(Eigen::Vector3d::Zero()) {}
  // The quaternion is normalised; it must not be zero.
  Pose(const Eigen::Quaterniond& q, const Eigen::Vector3d& t);
  Pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t);

  static Pose Identity() { return Pose(); }
  // SE(3) exponential of xi = [rho; phi].
  static Pose Exp(const Vector6& xi);
  // Decoupled interpolation: slerp on rotation, linear on translation; s in [0, 1] gives a..b.
  // This is what trajectory evaluation tools use to interpolate between stamped poses.
  static Pose Interpolate(const Pose& a, const Pose& b, double s);

  const Eigen::Quaterniond& quaternion() const { return q_; }
  const Eigen::Vector3d& translation() const { return t_; }
  Eigen::Matrix3d rotation() const { return q_.toRotationMatrix(); }
  Eigen::Matrix4d Matrix() const;

  // SE(3) logarithm, the inverse of Exp for rotation angles in [0, pi).
  Vector6 Log() const;
  Pose Inverse() const;

  Pose operator*(const Pose& other) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return q_ * p + t_; }

  // Same transform within tolerances on translation (metres) and rotation angle (radians).
  bool IsApprox(const Pose& other, double tol_translation = 1e-9, double tol_rotation = 1e-9) const;

 private:
  Eigen::Quaterniond q_;
  Eigen::Vector3d t_;
};

std::ostream& operator<<(std::ostream& os, const Pose& pose);

// Skew-symmetric matrix [v]x so that [v]x w = v x w.
Eigen::Matrix3d Hat(const Eigen::Vector3d& v);

}  // namespace bimslam
