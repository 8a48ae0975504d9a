// An as-planned wall of the BIM: a straight vertical slab described by its centre line.
//
// Geometry: the centre line runs from `start` to `end` at the wall's base elevation (z of both
// points). The horizontal unit `normal` is z x (end - start) / |end - start|, i.e. it points to
// the left of the centre line. The wall occupies [-thickness/2, +thickness/2] along the normal
// and [base, base + height] in z. Its two faces are planes at +-thickness/2 whose normals point
// away from the wall: face +1 has the wall's normal, face -1 the opposite one. A camera sees the
// face whose normal points towards it; that face, not the centre plane, is what a detected wall
// is matched against.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "bimslam/core/plane.h"

namespace bimslam::bim {

enum class OpeningKind { kDoor, kWindow, kOpening };

const char* ToString(OpeningKind kind);
bool ParseOpeningKind(const std::string& text, OpeningKind* kind);

// A hole through the wall. Offsets are along the centre line from `start`; sill is above the
// wall's base.
struct Opening {
  std::string id;
  OpeningKind kind = OpeningKind::kOpening;
  double offset = 0.0;  // m, from the wall start to the opening's near edge
  double width = 0.0;   // m
  double sill = 0.0;    // m, bottom of the opening above the wall base (0 for doors)
  double height = 0.0;  // m
};

struct Wall {
  std::string id;    // IFC GlobalId, CSV tag or JSON id; unique within a model
  std::string name;  // human-readable, may be empty
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
  Eigen::Vector3d end = Eigen::Vector3d::UnitX();
  double height = 3.0;                                // m
  double thickness = 0.2;                             // m
  Eigen::Vector3d normal = Eigen::Vector3d::UnitY();  // horizontal, unit, left of start -> end
  std::string storey;                                 // storey id (empty when the source has none)
  std::vector<Opening> openings;

  double base_elevation() const { return start.z(); }
  double length() const { return (end - start).head<2>().norm(); }
  // Unit direction of the centre line, start -> end.
  Eigen::Vector3d direction() const;
  // Middle of the slab: centre line midpoint at half height.
  Eigen::Vector3d centroid() const;
  Plane centre_plane() const;
  // side = +1 or -1; normal points away from the wall.
  Plane face(int side) const;
  // The centroid of one face (the centroid moved by thickness/2 to that side).
  Eigen::Vector3d face_centroid(int side) const;

  // The normal implied by start and end (z x direction).
  static Eigen::Vector3d NormalFor(const Eigen::Vector3d& start, const Eigen::Vector3d& end);

  // Every broken invariant in words: non-finite values, zero length, non-positive height or
  // thickness, a normal that is not the horizontal unit left of the centre line, openings
  // outside the wall.
  std::vector<std::string> Validate() const;
};

}  // namespace bimslam::bim
