// Infinite planes in Hessian normal form n.p + d = 0, |n| = 1, with the minimal
// (azimuth, elevation, distance) parameterisation and the plane difference operator of the
// ivS-Graphs paper (Sec. III-C), exactly as DESIGN.md defines them:
//   azimuth = atan2(n_y, n_x), elevation = atan2(n_z, |(n_x, n_y)|), distance = -d,
//   R(n) = Rz(azimuth) Ry(-elevation) maps e_x onto n,
//   a (-) b = (az(m), el(m), dist_a - dist_b) with m = R(n_a)^T n_b.
#pragma once

#include <Eigen/Core>
#include <iosfwd>

#include "bimslam/core/pose.h"

namespace bimslam {

class Plane {
 public:
  // The normal is normalised; it must not be zero.
  Plane(const Eigen::Vector3d& normal, double d);
  static Plane FromPointNormal(const Eigen::Vector3d& point, const Eigen::Vector3d& normal);
  // From the minimal form (azimuth, elevation, distance).
  static Plane FromMinimal(const Eigen::Vector3d& minimal);

  const Eigen::Vector3d& normal() const { return n_; }
  double d() const { return d_; }
  // Signed distance of the plane from the origin along its normal (= -d).
  double distance() const { return -d_; }
  double Azimuth() const;
  double Elevation() const;
  Eigen::Vector3d Minimal() const;
  // R(n): the rotation taking e_x onto the normal.
  Eigen::Matrix3d Basis() const;

  // Signed distance of a point: positive on the side the normal points to.
  double SignedDistance(const Eigen::Vector3d& p) const { return n_.dot(p) + d_; }
  // The plane expressed in frame a, given T_a_b and the plane in frame b.
  Plane Transformed(const Pose& T_a_b) const;
  // The same surface with the opposite orientation.
  Plane Flipped() const { return Plane(-n_, -d_); }

  // Local perturbation: normal R(n) * u(delta_az, delta_el), distance + delta_dist, where
  // u(az, el) is the unit vector of azimuth az and elevation el. Oplus(0) is the plane itself,
  // and Ominus(*this, Oplus(delta)) = (delta_az, delta_el, -delta_dist) for small angles.
  Plane Oplus(const Eigen::Vector3d& delta) const;

  bool IsApprox(const Plane& other, double tol = 1e-9) const;

 private:
  Eigen::Vector3d n_;
  double d_;
};

// The paper's plane difference a (-) b (see the header comment). Zero for equal planes; the
// two orientations of one surface are far apart (azimuth pi), so opposite wall faces never match.
Eigen::Vector3d Ominus(const Plane& a, const Plane& b);

// The angle (rad) between two unit vectors, such as two planes' normals: 0 alike, pi opposite.
double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

// Unit vector of the given azimuth and elevation.
Eigen::Vector3d UnitFromAngles(double azimuth, double elevation);

std::ostream& operator<<(std::ostream& os, const Plane& plane);

}  // namespace bimslam
