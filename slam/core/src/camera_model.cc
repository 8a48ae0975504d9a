#include "bimslam/core/camera_model.h"

#include <Eigen/LU>
#include <cmath>
#include <ostream>

namespace bimslam {

CameraModel CameraModel::Pinhole(int width, int height, double fx, double fy, double cx, double cy,
                                 const std::array<double, 5>& distortion) {
  CameraModel c;
  c.width = width;
  c.height = height;
  c.fx = fx;
  c.fy = fy;
  c.cx = cx;
  c.cy = cy;
  c.distortion = distortion;
  return c;
}

bool CameraModel::HasDistortion() const {
  for (double k : distortion) {
    if (k != 0.0) return true;
  }
  return false;
}

Eigen::Vector2d CameraModel::Distort(const Eigen::Vector2d& xy) const {
  if (!HasDistortion()) return xy;
  const auto& [k1, k2, p1, p2, k3] = distortion;
  const double x = xy.x();
  const double y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
          y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y};
}

Eigen::Vector2d CameraModel::Undistort(const Eigen::Vector2d& xy_distorted) const {
  if (!HasDistortion()) return xy_distorted;
  // Gauss-Newton on Distort(xy) = xy_distorted, with a numerically differentiated 2x2 Jacobian;
  // converges in a few steps for the moderate distortion of RGB-D cameras.
  Eigen::Vector2d xy = xy_distorted;
  constexpr double kStep = 1e-7;
  for (int iteration = 0; iteration < 20; ++iteration) {
    const Eigen::Vector2d residual = Distort(xy) - xy_distorted;
    if (residual.squaredNorm() < 1e-24) break;
    Eigen::Matrix2d J;
    J.col(0) = (Distort(xy + Eigen::Vector2d(kStep, 0.0)) - Distort(xy)) / kStep;
    J.col(1) = (Distort(xy + Eigen::Vector2d(0.0, kStep)) - Distort(xy)) / kStep;
    xy -= J.inverse() * residual;
  }
  return xy;
}

std::optional<Eigen::Vector2d> CameraModel::Project(const Eigen::Vector3d& p_c) const {
  if (!(p_c.z() > 0.0)) return std::nullopt;
  const Eigen::Vector2d xy = Distort(p_c.head<2>() / p_c.z());
  return Eigen::Vector2d(fx * xy.x() + cx, fy * xy.y() + cy);
}

Eigen::Vector3d CameraModel::Unproject(const Eigen::Vector2d& uv, double z) const {
  const Eigen::Vector2d xy = Undistort({(uv.x() - cx) / fx, (uv.y() - cy) / fy});
  return {xy.x() * z, xy.y() * z, z};
}

bool CameraModel::InImage(const Eigen::Vector2d& uv) const {
  return uv.x() >= -0.5 && uv.y() >= -0.5 && uv.x() < width - 0.5 && uv.y() < height - 0.5;
}

CameraModel CameraModel::Scaled(int new_width, int new_height) const {
  CameraModel scaled = *this;
  const double sx = static_cast<double>(new_width) / width;
  const double sy = static_cast<double>(new_height) / height;
  scaled.width = new_width;
  scaled.height = new_height;
  scaled.fx = fx * sx;
  scaled.fy = fy * sy;
  // Pixel centres sit at integer coordinates, so the image edge is at -0.5.
  scaled.cx = (cx + 0.5) * sx - 0.5;
  scaled.cy = (cy + 0.5) * sy - 0.5;
  return scaled;
}

std::vector<std::string> CameraModel::Validate() const {
  std::vector<std::string> problems;
  if (width <= 0 || height <= 0) problems.push_back("image size must be positive");
  if (!(fx > 0.0) || !(fy > 0.0)) problems.push_back("focal lengths fx, fy must be positive");
  if (!std::isfinite(cx) || !std::isfinite(cy)) problems.push_back("principal point must be finite");
  for (double k : distortion) {
    if (!std::isfinite(k)) {
      problems.push_back("distortion coefficients must be finite");
      break;
    }
  }
  return problems;
}

std::ostream& operator<<(std::ostream& os, const CameraModel& c) {
  os << "CameraModel(" << c.width << "x" << c.height << ", fx=" << c.fx << ", fy=" << c.fy << ", cx=" << c.cx
     << ", cy=" << c.cy << ", k1..k3=[";
  for (size_t i = 0; i < c.distortion.size(); ++i) os << (i ? ", " : "") << c.distortion[i];
  return os << "])";
}

}  // namespace bimslam
