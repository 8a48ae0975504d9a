// Walls in the Ceres problems: the plane manifold (Plus and Minus built on the minimal
// azimuth-elevation-distance form), the paper's plane difference in templated form, and the
// pose-wall factor (T_c_w * pi_w) (-) pi~_c whitened by the plane fit's covariance.
#pragma once

#include <ceres/autodiff_manifold.h>
#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "bimslam/core/plane.h"
#include "bimslam/slam/walls.h"

namespace bimslam::slam {

// R(n) = Rz(az) Ry(-el), the minimal form's basis taking e_x onto the unit normal n.
template <typename T>
Eigen::Matrix<T, 3, 3> MinimalBasis(const Eigen::Matrix<T, 3, 1>& n) {
  using std::sqrt;
  const T c = sqrt(n.x() * n.x() + n.y() * n.y());
  const T ca = n.x() / c, sa = n.y() / c, ce = c, se = n.z();
  Eigen::Matrix<T, 3, 3> R;
  R << ca * ce, -sa, -ca * se, sa * ce, ca, -sa * se, se, T(0), ce;
  return R;
}

// a (-) b for planes given by unit normals and distances (dist = -d).
template <typename T, typename U>
Eigen::Matrix<T, 3, 1> PlaneOminus(const Eigen::Matrix<T, 3, 1>& n_a, const T& dist_a,
                                   const Eigen::Matrix<U, 3, 1>& n_b, const U& dist_b) {
  using std::atan2;
  using std::sqrt;
  const Eigen::Matrix<T, 3, 1> m = MinimalBasis<T>(n_a).transpose() * n_b.template cast<T>();
  return {atan2(m.y(), m.x()), atan2(m.z(), sqrt(m.x() * m.x() + m.y() * m.y())), dist_a - T(dist_b)};
}

// A basis for the manifold's chart at n: the minimal form's own, except near its poles
// (|n_z| > 0.9, e.g. a floor in the world frame), where it is taken in a frame turned a
// quarter about x. Both map e_x onto n, so Plus(x, 0) = x in either chart.
template <typename T>
Eigen::Matrix<T, 3, 3> ChartBasis(const Eigen::Matrix<T, 3, 1>& n) {
  using std::abs;
  if (abs(n.z()) < T(0.9)) return MinimalBasis<T>(n);
  Eigen::Matrix<T, 3, 3> Rx;
  Rx << T(1), T(0), T(0), T(0), T(0), T(-1), T(0), T(1), T(0);
  const Eigen::Matrix<T, 3, 1> turned = Rx * n;
  return Rx.transpose() * MinimalBasis<T>(turned);
}

// Planes stored as (n_x, n_y, n_z, d); the tangent is (d_azimuth, d_elevation, d_distance).
struct PlaneManifoldFunctor {
  template <typename T>
  bool Plus(const T* x, const T* delta, T* x_plus_delta) const {
    using std::cos;
    using std::sin;
    const Eigen::Matrix<T, 3, 1> n(x[0], x[1], x[2]);
    const Eigen::Matrix<T, 3, 1> u(cos(delta[1]) * cos(delta[0]), cos(delta[1]) * sin(delta[0]), sin(delta[1]));
    const Eigen::Matrix<T, 3, 1> n_new = (ChartBasis<T>(n) * u).normalized();
    x_plus_delta[0] = n_new.x();
    x_plus_delta[1] = n_new.y();
    x_plus_delta[2] = n_new.z();
    x_plus_delta[3] = x[3] - delta[2];  // distance = -d grows by delta
    return true;
  }

  template <typename T>
  bool Minus(const T* y, const T* x, T* y_minus_x) const {
    using std::atan2;
    using std::sqrt;
    const Eigen::Matrix<T, 3, 1> n_x(x[0], x[1], x[2]), n_y(y[0], y[1], y[2]);
    const Eigen::Matrix<T, 3, 1> m = ChartBasis<T>(n_x).transpose() * n_y;
    y_minus_x[0] = atan2(m.y(), m.x());
    y_minus_x[1] = atan2(m.z(), sqrt(m.x() * m.x() + m.y() * m.y()));
    y_minus_x[2] = x[3] - y[3];
    return true;
  }
};

inline ceres::Manifold* NewPlaneManifold() { return new ceres::AutoDiffManifold<PlaneManifoldFunctor, 4, 3>; }

using PlaneBlock = std::array<double, 4>;
inline PlaneBlock ToBlock(const Plane& p) { return {p.normal().x(), p.normal().y(), p.normal().z(), p.d()}; }
inline Plane FromBlock(const PlaneBlock& b) { return Plane(Eigen::Vector3d(b[0], b[1], b[2]), b[3]); }

// (T_c_w * pi_w) (-) pi~_c, evaluated in the observation's fit frame (R_fit_c * camera): a fixed
// rotation of both planes, which leaves the difference's size unchanged to first order and
// keeps the normals off the minimal form's poles. Whitened by the fit's covariance.
struct PoseWallResidual {
  PoseWallResidual(const PlaneObservation& observation, double sigma_scale) : R_fit_c_(observation.R_fit_c) {
    const Plane in_fit = observation.plane_c.Transformed(Pose(observation.R_fit_c, Eigen::Vector3d::Zero()));
    n_obs_ = in_fit.normal();
    dist_obs_ = in_fit.distance();
    const Eigen::Matrix3d information = (observation.covariance * sigma_scale * sigma_scale).inverse();
    sqrt_information_ = Eigen::LLT<Eigen::Matrix3d>(information).matrixU();
  }

  template <typename T>
  bool operator()(const T* q_c_w, const T* t_c_w, const T* wall_w, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(q_c_w);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t(t_c_w);
    const Eigen::Matrix<T, 3, 1> n_w(wall_w[0], wall_w[1], wall_w[2]);
    const Eigen::Matrix<T, 3, 1> n_c = q * n_w;
    const T d_c = wall_w[3] - n_c.dot(t);
    const Eigen::Matrix<T, 3, 1> n_fit = R_fit_c_.cast<T>() * n_c;
    const Eigen::Matrix<T, 3, 1> e = PlaneOminus<T, double>(n_fit, -d_c, n_obs_, dist_obs_);
    const Eigen::Matrix<T, 3, 1> r = sqrt_information_.cast<T>() * e;
    residual[0] = r[0];
    residual[1] = r[1];
    residual[2] = r[2];
    return true;
  }

  static ceres::CostFunction* Create(const PlaneObservation& observation, double sigma_scale) {
    return new ceres::AutoDiffCostFunction<PoseWallResidual, 3, 4, 3, 4>(
        new PoseWallResidual(observation, sigma_scale));
  }

 private:
  Eigen::Matrix3d R_fit_c_;
  Eigen::Vector3d n_obs_;
  double dist_obs_;
  Eigen::Matrix3d sqrt_information_;
};

// The same with the wall held fixed (the frame's pose optimisation).
struct PoseFixedWallResidual {
  PoseFixedWallResidual(const PoseWallResidual& residual, const Plane& wall_w)
      : residual_(residual), wall_(ToBlock(wall_w)) {}
  template <typename T>
  bool operator()(const T* q_c_w, const T* t_c_w, T* out) const {
    const T wall[4] = {T(wall_[0]), T(wall_[1]), T(wall_[2]), T(wall_[3])};
    return residual_(q_c_w, t_c_w, wall, out);
  }
  static ceres::CostFunction* Create(const PoseWallResidual& residual, const Plane& wall_w) {
    return new ceres::AutoDiffCostFunction<PoseFixedWallResidual, 3, 4, 3>(new PoseFixedWallResidual(residual, wall_w));
  }

 private:
  PoseWallResidual residual_;
  PlaneBlock wall_;
};

// A map point in a wall's region held on the wall's plane: (n . p + d) / sigma.
struct PointOnWallResidual {
  explicit PointOnWallResidual(double sigma) : inv_sigma_(1.0 / sigma) {}

  template <typename T>
  bool operator()(const T* wall_w, const T* p_w, T* residual) const {
    residual[0] = (wall_w[0] * p_w[0] + wall_w[1] * p_w[1] + wall_w[2] * p_w[2] + wall_w[3]) * T(inv_sigma_);
    return true;
  }

  static ceres::CostFunction* Create(double sigma) {
    return new ceres::AutoDiffCostFunction<PointOnWallResidual, 1, 4, 3>(new PointOnWallResidual(sigma));
  }

 private:
  double inv_sigma_;
};

// A matched map wall pulled onto its BIM face (fixed, in the map frame): w_S (-) w_BIM,
// whitened by the information (beta * max(s, s_min))^-1 I of the match's score s.
struct WallToBimResidual {
  WallToBimResidual(const Plane& bim_face_map, double sqrt_information)
      : n_bim_(bim_face_map.normal()), dist_bim_(bim_face_map.distance()), sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* wall_w, T* residual) const {
    const Eigen::Matrix<T, 3, 1> n(wall_w[0], wall_w[1], wall_w[2]);
    const Eigen::Matrix<T, 3, 1> e = PlaneOminus<T, double>(n, -wall_w[3], n_bim_, dist_bim_);
    for (int k = 0; k < 3; ++k) residual[k] = e[k] * T(sqrt_information_);
    return true;
  }

  static ceres::CostFunction* Create(const Plane& bim_face_map, double sqrt_information) {
    return new ceres::AutoDiffCostFunction<WallToBimResidual, 3, 4>(
        new WallToBimResidual(bim_face_map, sqrt_information));
  }

 private:
  Eigen::Vector3d n_bim_;
  double dist_bim_;
  double sqrt_information_;
};

// Relative pose of two keyframes held near its value at the optimisation's start (the point
// map's constraint on the structure optimisation): the error of T_i_j = T_i_w T_j_w^-1 as
// (translation in frame i, rotation vector), whitened by a 6x6 square-root information U
// (U^T U = the information in those coordinates).
struct RelativePoseResidual {
  using Matrix6d = Eigen::Matrix<double, 6, 6>;
  RelativePoseResidual(const Pose& T_i_j, const Matrix6d& sqrt_information)
      : q_ij_(T_i_j.quaternion()), t_ij_(T_i_j.translation()), sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* q_i, const T* t_i, const T* q_j, const T* t_j, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> qi(q_i), qj(q_j);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> ti(t_i), tj(t_j);
    const Eigen::Quaternion<T> q_est = qi * qj.conjugate();
    const Eigen::Matrix<T, 3, 1> t_est = ti - q_est * tj;
    const Eigen::Quaternion<T> dq = q_ij_.cast<T>().conjugate() * q_est;
    Eigen::Matrix<T, 6, 1> e;
    e.template head<3>() = t_est - t_ij_.cast<T>();
    const T sign = dq.w() < T(0) ? T(-1) : T(1);
    e.template tail<3>() = T(2) * sign * dq.vec();
    Eigen::Map<Eigen::Matrix<T, 6, 1>> r(residual);
    r = sqrt_information_.cast<T>() * e;
    return true;
  }

  static ceres::CostFunction* Create(const Pose& T_i_j, const Matrix6d& sqrt_information) {
    return new ceres::AutoDiffCostFunction<RelativePoseResidual, 6, 4, 3, 4, 3>(
        new RelativePoseResidual(T_i_j, sqrt_information));
  }

 private:
  Eigen::Quaterniond q_ij_;
  Eigen::Vector3d t_ij_;
  Matrix6d sqrt_information_;
};

}  // namespace bimslam::slam
