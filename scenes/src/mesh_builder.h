// Internal: adding flat-shaded quads, boxes and prisms to a scene mesh, with texture
// coordinates in physical units.
#pragma once

#include <Eigen/Geometry>

#include "bimslam/scenes/scene.h"

namespace bimslam::scenes::internal {

class MeshBuilder {
 public:
  // Adds to meshes[index]; held by index because the vector may grow while this builder lives.
  // uv_repeat_m: metres per texture repeat (texel size x texture size) of the mesh's material.
  MeshBuilder(std::vector<Mesh>* meshes, size_t index, double uv_repeat_m)
      : meshes_(meshes), index_(index), repeat_(uv_repeat_m) {}

  // A planar quad a, b, c, d, counter-clockwise seen from the side its normal points to.
  // Texture u runs along u_axis, v along normal x u_axis, both from world coordinates so that
  // neighbouring quads of one surface continue the pattern.
  void Quad(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c, const Eigen::Vector3d& d,
            const Eigen::Vector3d& u_axis);

  // As Quad, with the corners reordered if needed so that the face normal is `normal`.
  void OrientedQuad(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                    const Eigen::Vector3d& d, const Eigen::Vector3d& normal, const Eigen::Vector3d& u_axis);

  // A box: centre, half sizes along its own axes, turned by `yaw` about z; six outward faces.
  void Box(const Eigen::Vector3d& centre, const Eigen::Vector3d& half, double yaw = 0.0);
  // A box given by its frame: origin corner and three edge vectors (right-handed).
  void Parallelepiped(const Eigen::Vector3d& origin, const Eigen::Vector3d& ex, const Eigen::Vector3d& ey,
                      const Eigen::Vector3d& ez);
  // A closed prism of `sides` around the segment a-b (pipes, tubes, buckets).
  void Cylinder(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius, int sides = 8);

 private:
  Mesh& mesh() { return (*meshes_)[index_]; }

  std::vector<Mesh>* meshes_;
  size_t index_;
  double repeat_;
};

}  // namespace bimslam::scenes::internal
