#include "bimslam/bim/wall.h"

#include <cmath>
#include <sstream>

namespace bimslam::bim {
namespace {

bool AllFinite(const Eigen::Vector3d& v) { return v.allFinite(); }

}  // namespace

const char* ToString(OpeningKind kind) {
  switch (kind) {
    case OpeningKind::kDoor:
      return "door";
    case OpeningKind::kWindow:
      return "window";
    case OpeningKind::kOpening:
      return "opening";
  }
  return "opening";
}

bool ParseOpeningKind(const std::string& text, OpeningKind* kind) {
  for (OpeningKind k : {OpeningKind::kDoor, OpeningKind::kWindow, OpeningKind::kOpening}) {
    if (text == ToString(k)) {
      *kind = k;
      return true;
    }
  }
  return false;
}

Eigen::Vector3d Wall::direction() const {
  Eigen::Vector3d d = end - start;
  d.z() = 0.0;
  return d.normalized();
}

Eigen::Vector3d Wall::centroid() const {
  Eigen::Vector3d c = 0.5 * (start + end);
  c.z() = base_elevation() + 0.5 * height;
  return c;
}

Plane Wall::centre_plane() const { return Plane::FromPointNormal(start, normal); }

Plane Wall::face(int side) const {
  const double s = side >= 0 ? 1.0 : -1.0;
  return Plane::FromPointNormal(start + s * 0.5 * thickness * normal, s * normal);
}

Eigen::Vector3d Wall::face_centroid(int side) const {
  const double s = side >= 0 ? 1.0 : -1.0;
  return centroid() + s * 0.5 * thickness * normal;
}

Eigen::Vector3d Wall::NormalFor(const Eigen::Vector3d& start, const Eigen::Vector3d& end) {
  const Eigen::Vector2d d = (end - start).head<2>().normalized();
  return {-d.y(), d.x(), 0.0};
}

std::vector<std::string> Wall::Validate() const {
  std::vector<std::string> problems;
  const std::string who = "wall '" + id + "': ";
  if (id.empty()) problems.push_back("wall with an empty id");
  if (!AllFinite(start) || !AllFinite(end) || !AllFinite(normal) || !std::isfinite(height) ||
      !std::isfinite(thickness)) {
    problems.push_back(who + "non-finite value");
    return problems;
  }
  if (std::abs(start.z() - end.z()) > 1e-6) {
    problems.push_back(who + "start and end must be at the same (base) elevation");
  }
  if (length() < 1e-6) problems.push_back(who + "zero length");
  if (!(height > 0.0)) problems.push_back(who + "height must be positive");
  if (!(thickness > 0.0)) problems.push_back(who + "thickness must be positive");
  if (length() >= 1e-6 && (normal - NormalFor(start, end)).norm() > 1e-6) {
    std::ostringstream text;
    text << who << "normal (" << normal.transpose() << ") must be the horizontal unit vector left of start->end ("
         << NormalFor(start, end).transpose() << ")";
    problems.push_back(text.str());
  }
  const double tolerance = 1e-6;
  for (const Opening& o : openings) {
    const std::string where = who + "opening '" + o.id + "': ";
    if (!(o.width > 0.0) || !(o.height > 0.0)) {
      problems.push_back(where + "width and height must be positive");
    }
    if (o.offset < -tolerance || o.offset + o.width > length() + tolerance) {
      problems.push_back(where + "lies outside the wall's length");
    }
    if (o.sill < -tolerance || o.sill + o.height > height + tolerance) {
      problems.push_back(where + "lies outside the wall's height");
    }
  }
  return problems;
}

}  // namespace bimslam::bim
