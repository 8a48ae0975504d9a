#include "bimslam/core/plane.h"

#include <cassert>
#include <algorithm>
#include <cmath>
#include <ostream>

namespace bimslam {
namespace {

double AzimuthOf(const Eigen::Vector3d& n) { return std::atan2(n.y(), n.x()); }
double ElevationOf(const Eigen::Vector3d& n) { return std::atan2(n.z(), n.head<2>().norm()); }

Eigen::Matrix3d BasisOf(double azimuth, double elevation) {
  return (Eigen::AngleAxisd(azimuth, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(-elevation, Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}

}  // namespace

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.dot(b), -1.0, 1.0));
}

Eigen::Vector3d UnitFromAngles(double azimuth, double elevation) {
  const double c = std::cos(elevation);
  return {c * std::cos(azimuth), c * std::sin(azimuth), std::sin(elevation)};
}

Plane::Plane(const Eigen::Vector3d& normal, double d) {
  const double norm = normal.norm();
  assert(norm > 0.0);
  n_ = normal / norm;
  d_ = d / norm;
}

Plane Plane::FromPointNormal(const Eigen::Vector3d& point, const Eigen::Vector3d& normal) {
  const Eigen::Vector3d n = normal.normalized();
  return Plane(n, -n.dot(point));
}

Plane Plane::FromMinimal(const Eigen::Vector3d& minimal) {
  return Plane(UnitFromAngles(minimal.x(), minimal.y()), -minimal.z());
}

double Plane::Azimuth() const { return AzimuthOf(n_); }
double Plane::Elevation() const { return ElevationOf(n_); }
Eigen::Vector3d Plane::Minimal() const { return {Azimuth(), Elevation(), distance()}; }
Eigen::Matrix3d Plane::Basis() const { return BasisOf(Azimuth(), Elevation()); }

Plane Plane::Transformed(const Pose& T_a_b) const {
  const Eigen::Vector3d n_a = T_a_b.quaternion() * n_;
  return Plane(n_a, d_ - n_a.dot(T_a_b.translation()));
}

Plane Plane::Oplus(const Eigen::Vector3d& delta) const {
  const Eigen::Vector3d n = Basis() * UnitFromAngles(delta.x(), delta.y());
  return Plane(n, -(distance() + delta.z()));
}

bool Plane::IsApprox(const Plane& other, double tol) const {
  return (n_ - other.n_).norm() <= tol && std::abs(d_ - other.d_) <= tol;
}

Eigen::Vector3d Ominus(const Plane& a, const Plane& b) {
  const Eigen::Vector3d m = a.Basis().transpose() * b.normal();
  return {AzimuthOf(m), ElevationOf(m), a.distance() - b.distance()};
}

std::ostream& operator<<(std::ostream& os, const Plane& plane) {
  const auto& n = plane.normal();
  return os << "Plane(n=[" << n.x() << ", " << n.y() << ", " << n.z() << "], d=" << plane.d() << ")";
}

}  // namespace bimslam
