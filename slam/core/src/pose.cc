#include "bimslam/core/pose.h"

#include <cassert>
#include <cmath>
#include <ostream>

namespace bimslam {
namespace {

// Below this rotation angle the closed forms of the SE(3) Jacobian coefficients cancel
// catastrophically; their Taylor series (exact to double precision here) are used instead.
constexpr double kSeriesAngle = 1e-2;
constexpr double kSmallAngle = 1e-5;  // for the quaternion exponential

// V(phi) of the SE(3) exponential: t = V(phi) rho, V = I + B [phi]x + C [phi]x^2.
Eigen::Matrix3d LeftJacobianSO3(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const double theta2 = theta * theta;
  const Eigen::Matrix3d K = Hat(phi);
  double B, C;
  if (theta < kSeriesAngle) {
    B = 0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0;
    C = 1.0 / 6.0 - theta2 / 120.0 + theta2 * theta2 / 5040.0;
  } else {
    const double s = std::sin(0.5 * theta);
    B = 2.0 * s * s / theta2;  // (1 - cos) / theta^2 without cancellation
    C = (theta - std::sin(theta)) / (theta2 * theta);
  }
  return Eigen::Matrix3d::Identity() + B * K + C * K * K;
}

// V(phi)^-1 = I - [phi]x / 2 + D [phi]x^2.
Eigen::Matrix3d InverseLeftJacobianSO3(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const double theta2 = theta * theta;
  const Eigen::Matrix3d K = Hat(phi);
  double D;
  if (theta < kSeriesAngle) {
    D = 1.0 / 12.0 + theta2 / 720.0 + theta2 * theta2 / 30240.0;
  } else {
    const double half = 0.5 * theta;
    D = (1.0 - half * std::cos(half) / std::sin(half)) / theta2;
  }
  return Eigen::Matrix3d::Identity() - 0.5 * K + D * K * K;
}

// Rotation vector of a unit quaternion, angle in [0, pi].
Eigen::Vector3d LogSO3(Eigen::Quaterniond q) {
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d v = q.vec();
  const double sin_half = v.norm();
  if (sin_half < 1e-12) return 2.0 * v;  // first-order: theta ~ 2 sin(theta/2)
  const double theta = 2.0 * std::atan2(sin_half, q.w());
  return v * (theta / sin_half);
}

Eigen::Quaterniond ExpSO3(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  if (theta < kSmallAngle) {
    Eigen::Quaterniond q(1.0, 0.5 * phi.x(), 0.5 * phi.y(), 0.5 * phi.z());
    return q.normalized();
  }
  return Eigen::Quaterniond(Eigen::AngleAxisd(theta, phi / theta));
}

}  // namespace

Eigen::Matrix3d Hat(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

Pose::Pose(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) : q_(q.normalized()), t_(t) {
  assert(q.norm() > 0.0);
}

Pose::Pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) : q_(Eigen::Quaterniond(R).normalized()), t_(t) {}

Pose Pose::Exp(const Vector6& xi) {
  const Eigen::Vector3d rho = xi.head<3>();
  const Eigen::Vector3d phi = xi.tail<3>();
  return Pose(ExpSO3(phi), LeftJacobianSO3(phi) * rho);
}

Pose::Vector6 Pose::Log() const {
  const Eigen::Vector3d phi = LogSO3(q_);
  Vector6 xi;
  xi.head<3>() = InverseLeftJacobianSO3(phi) * t_;
  xi.tail<3>() = phi;
  return xi;
}

Pose Pose::Interpolate(const Pose& a, const Pose& b, double s) {
  return Pose(a.q_.slerp(s, b.q_), (1.0 - s) * a.t_ + s * b.t_);
}

Eigen::Matrix4d Pose::Matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation();
  m.topRightCorner<3, 1>() = t_;
  return m;
}

Pose Pose::Inverse() const {
  const Eigen::Quaterniond q_inv = q_.conjugate();
  return Pose(q_inv, -(q_inv * t_));
}

Pose Pose::operator*(const Pose& other) const { return Pose(q_ * other.q_, q_ * other.t_ + t_); }

bool Pose::IsApprox(const Pose& other, double tol_translation, double tol_rotation) const {
  const double angle = q_.angularDistance(other.q_);
  return (t_ - other.t_).norm() <= tol_translation && angle <= tol_rotation;
}

std::ostream& operator<<(std::ostream& os, const Pose& pose) {
  const auto& q = pose.quaternion();
  const auto& t = pose.translation();
  return os << "Pose(t=[" << t.x() << ", " << t.y() << ", " << t.z() << "], q(xyzw)=[" << q.x() << ", " << q.y() << ", "
            << q.z() << ", " << q.w() << "])";
}

}  // namespace bimslam
