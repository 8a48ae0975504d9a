#include "bimslam/bim/wall_fit.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <cstdio>
#include <cstdlib>

namespace bimslam::bim {
namespace {

struct FaceInfo {
  Eigen::Vector3d normal;
  double area;
};

// Newell's method: area-weighted normal of a planar (or nearly planar) polygon.
FaceInfo DescribeFace(const Polygon3& polygon) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < polygon.size(); ++i) {
    sum += polygon[i].cross(polygon[(i + 1) % polygon.size()]);
  }
  const double twice_area = sum.norm();
  if (twice_area <= 0.0) return {Eigen::Vector3d::Zero(), 0.0};
  return {sum / twice_area, 0.5 * twice_area};
}

std::string Degrees(double rad) {
  std::ostringstream s;
  s.precision(3);
  s << rad * 180.0 / M_PI << " deg";
  return s.str();
}

}  // namespace

WallFit FitWall(const std::vector<Polygon3>& faces, const WallFitOptions& options,
                const std::optional<Eigen::Vector3d>& direction_hint) {
  std::vector<FaceInfo> infos;
  infos.reserve(faces.size());
  double total_area = 0.0;
  for (const Polygon3& polygon : faces) {
    if (polygon.size() < 3) continue;
    infos.push_back(DescribeFace(polygon));
    total_area += infos.back().area;
  }
  if (infos.empty() || total_area <= 0.0) return {std::nullopt, "no body geometry"};

  // Main face orientation: principal axis of the area-weighted normal tensor over the faces
  // that are not (near) horizontal caps.
  Eigen::Matrix3d tensor = Eigen::Matrix3d::Zero();
  for (const FaceInfo& f : infos) {
    if (std::abs(f.normal.z()) < 0.9) tensor += f.area * f.normal * f.normal.transpose();
  }
  if (tensor.trace() <= 0.0) return {std::nullopt, "no vertical faces (not a wall-like solid)"};
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(tensor);
  const Eigen::Vector3d axis = solver.eigenvectors().col(2);
  const double tilt = std::asin(std::min(1.0, std::abs(axis.z())));
  if (tilt > options.max_tilt_rad) {
    return {std::nullopt, "sloped: main faces lean " + Degrees(tilt) + " from vertical"};
  }
  Eigen::Vector3d normal(axis.x(), axis.y(), 0.0);
  normal.normalize();
  // End faces (mitred ones above all) pull the principal axis off the main faces; refine it
  // from the faces that are nearly parallel to the main faces alone.
  for (int iteration = 0; iteration < 3; ++iteration) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const FaceInfo& f : infos) {
      const double alignment = f.normal.dot(normal);
      if (std::abs(alignment) >= std::cos(options.axis_tolerance_rad)) {
        sum += f.area * (alignment > 0.0 ? f.normal : Eigen::Vector3d(-f.normal));
      }
    }
    sum.z() = 0.0;
    if (sum.norm() <= 0.0) break;
    normal = sum.normalized();
  }
  Eigen::Vector3d direction(normal.y(), -normal.x(), 0.0);

  if (direction_hint && direction_hint->head<2>().norm() > 0.0) {
    if (direction.dot(*direction_hint) < 0.0) direction = -direction;
  } else if (direction.x() < -1e-9 || (std::abs(direction.x()) <= 1e-9 && direction.y() < 0.0)) {
    direction = -direction;
  }
  normal = Eigen::Vector3d(-direction.y(), direction.x(), 0.0);  // left of the centre line

  double n_min = std::numeric_limits<double>::infinity(), n_max = -n_min;
  double a_min = n_min, a_max = -n_min, z_min = n_min, z_max = -n_min;
  for (const Polygon3& polygon : faces) {
    for (const Eigen::Vector3d& p : polygon) {
      n_min = std::min(n_min, normal.dot(p));
      n_max = std::max(n_max, normal.dot(p));
      a_min = std::min(a_min, direction.dot(p));
      a_max = std::max(a_max, direction.dot(p));
      z_min = std::min(z_min, p.z());
      z_max = std::max(z_max, p.z());
    }
  }
  // A straight slab's two main faces are large planar regions on the extreme planes of the
  // solid, facing away from each other; they cover the slab's side but for its openings (and
  // the part above a sloped top). A curved or polygonal wall has only slivers there.
  const double cos_tol = std::cos(options.axis_tolerance_rad);
  double area_plus = 0.0, area_minus = 0.0;
  for (size_t i = 0; i < faces.size(); ++i) {
    if (faces[i].size() < 3) continue;
    const FaceInfo info = DescribeFace(faces[i]);
    const double alignment = info.normal.dot(normal);
    if (std::abs(alignment) < cos_tol) continue;
    const double target = alignment > 0.0 ? n_max : n_min;
    bool on_plane = true;
    for (const Eigen::Vector3d& p : faces[i]) {
      on_plane = on_plane && std::abs(normal.dot(p) - target) <= options.face_tolerance_m;
    }
    if (on_plane) (alignment > 0.0 ? area_plus : area_minus) += info.area;
  }
  const double side_area = (a_max - a_min) * (z_max - z_min);
  const double coverage = std::min(area_plus, area_minus) / side_area;
  if (coverage < options.min_face_coverage) {
    std::ostringstream reason;
    reason.precision(3);
    reason << "not a straight slab: its main faces cover only " << 100.0 * coverage
           << "% of its side (curved, polygonal or stepped wall)";
    return {std::nullopt, reason.str()};
  }
  Wall wall;
  wall.thickness = n_max - n_min;
  wall.height = z_max - z_min;
  const double n_mid = 0.5 * (n_min + n_max);
  wall.start = a_min * direction + n_mid * normal;
  wall.end = a_max * direction + n_mid * normal;
  wall.start.z() = wall.end.z() = z_min;
  wall.normal = normal;
  if (!(wall.thickness > 0.0) || !(wall.height > 0.0) || !(wall.length() > 0.0)) {
    return {std::nullopt, "degenerate solid (zero thickness, height or length)"};
  }
  return {wall, ""};
}

std::optional<WallSpan> SpanOnWall(const Wall& wall, const std::vector<Eigen::Vector3d>& points) {
  if (points.empty()) return std::nullopt;
  const Eigen::Vector3d direction = wall.direction();
  WallSpan span{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (const Eigen::Vector3d& p : points) {
    const double along = direction.dot(p - wall.start);
    const double up = p.z() - wall.base_elevation();
    span.along_min = std::min(span.along_min, along);
    span.along_max = std::max(span.along_max, along);
    span.up_min = std::min(span.up_min, up);
    span.up_max = std::max(span.up_max, up);
  }
  return span;
}

}  // namespace bimslam::bim
