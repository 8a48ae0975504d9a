// Geometry checks on built scenes shared by the scene tests.
#pragma once

#include <Eigen/Core>
#include <optional>

#include "bimslam/scenes/scene.h"

namespace bimslam::scenes::testing {

// Does the segment a-b cross any triangle of the scene? (Moller-Trumbore.)
inline bool SegmentHitsScene(const Scene& scene, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d dir = b - a;
  for (const Mesh& m : scene.meshes) {
    for (const auto& t : m.triangles) {
      const Eigen::Vector3d p0 = m.positions[t[0]].cast<double>(), p1 = m.positions[t[1]].cast<double>(),
                            p2 = m.positions[t[2]].cast<double>();
      const Eigen::Vector3d e1 = p1 - p0, e2 = p2 - p0, h = dir.cross(e2);
      const double det = e1.dot(h);
      if (std::abs(det) < 1e-12) continue;
      const Eigen::Vector3d s = a - p0;
      const double u = s.dot(h) / det;
      if (u < 0.0 || u > 1.0) continue;
      const Eigen::Vector3d q = s.cross(e1);
      const double v = dir.dot(q) / det;
      if (v < 0.0 || u + v > 1.0) continue;
      const double along = e2.dot(q) / det;
      if (along >= 0.0 && along <= 1.0) return true;
    }
  }
  return false;
}

// Area of the meshes realising one face of one BIM wall.
inline double FaceArea(const Scene& scene, int wall_index, int face) {
  double area = 0.0;
  for (const Mesh& m : scene.meshes) {
    if (m.label.semantic == SemanticClass::kWall && m.label.wall_index == wall_index && m.label.face == face) {
      area += m.Area();
    }
  }
  return area;
}

// Index of the space containing p, -1 outside all of them.
inline int SpaceAt(const std::vector<Space>& spaces, const Eigen::Vector2d& p) {
  for (size_t i = 0; i < spaces.size(); ++i) {
    if (spaces[i].Contains(p)) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace bimslam::scenes::testing
