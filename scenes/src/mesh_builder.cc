#include "mesh_builder.h"

#include <cmath>

namespace bimslam::scenes::internal {

void MeshBuilder::Quad(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                       const Eigen::Vector3d& d, const Eigen::Vector3d& u_axis) {
  const Eigen::Vector3d n = (b - a).cross(d - a).normalized();
  if (!n.allFinite()) return;  // degenerate: zero area
  Eigen::Vector3d u = (u_axis - u_axis.dot(n) * n);
  if (u.norm() < 1e-9) u = n.unitOrthogonal();
  u.normalize();
  const Eigen::Vector3d v = n.cross(u);
  Mesh& m = mesh();
  const auto base = static_cast<std::uint32_t>(m.positions.size());
  for (const Eigen::Vector3d* p : {&a, &b, &c, &d}) {
    m.positions.push_back(p->cast<float>());
    m.normals.push_back(n.cast<float>());
    m.uvs.emplace_back(static_cast<float>(u.dot(*p) / repeat_), static_cast<float>(v.dot(*p) / repeat_));
  }
  m.triangles.push_back({base, base + 1, base + 2});
  m.triangles.push_back({base, base + 2, base + 3});
}

void MeshBuilder::OrientedQuad(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                               const Eigen::Vector3d& d, const Eigen::Vector3d& normal, const Eigen::Vector3d& u_axis) {
  if ((b - a).cross(d - a).dot(normal) >= 0.0) {
    Quad(a, b, c, d, u_axis);
  } else {
    Quad(a, d, c, b, u_axis);
  }
}

void MeshBuilder::Parallelepiped(const Eigen::Vector3d& o, const Eigen::Vector3d& ex, const Eigen::Vector3d& ey,
                                 const Eigen::Vector3d& ez) {
  const Eigen::Vector3d p000 = o, p100 = o + ex, p010 = o + ey, p110 = o + ex + ey;
  const Eigen::Vector3d p001 = o + ez, p101 = o + ex + ez, p011 = o + ey + ez, p111 = o + ex + ey + ez;
  Quad(p000, p100, p101, p001, ex);  // -y
  Quad(p110, p010, p011, p111, ex);  // +y
  Quad(p100, p110, p111, p101, ey);  // +x
  Quad(p010, p000, p001, p011, ey);  // -x
  Quad(p001, p101, p111, p011, ex);  // top
  Quad(p010, p110, p100, p000, ex);  // bottom
}

void MeshBuilder::Box(const Eigen::Vector3d& centre, const Eigen::Vector3d& half, double yaw) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d ex = R.col(0) * 2 * half.x(), ey = R.col(1) * 2 * half.y(), ez = R.col(2) * 2 * half.z();
  Parallelepiped(centre - 0.5 * (ex + ey + ez), ex, ey, ez);
}

void MeshBuilder::Cylinder(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius, int sides) {
  const Eigen::Vector3d axis = (b - a).normalized();
  const Eigen::Vector3d e1 = axis.unitOrthogonal(), e2 = axis.cross(e1);
  std::vector<Eigen::Vector3d> ring;
  for (int i = 0; i < sides; ++i) {
    const double t = 2.0 * M_PI * i / sides;
    ring.push_back(radius * (std::cos(t) * e1 + std::sin(t) * e2));
  }
  for (int i = 0; i < sides; ++i) {
    const Eigen::Vector3d& r0 = ring[i];
    const Eigen::Vector3d& r1 = ring[(i + 1) % sides];
    Quad(a + r0, a + r1, b + r1, b + r0, axis);
  }
  // End caps as fans of quads (pairs of ring points with the centre twice).
  for (int i = 0; i < sides; i += 2) {
    const Eigen::Vector3d& r0 = ring[i];
    const Eigen::Vector3d& r1 = ring[(i + 1) % sides];
    const Eigen::Vector3d& r2 = ring[(i + 2) % sides];
    Quad(b + r0, b + r1, b + r2, b, e1);
    Quad(a + r2, a + r1, a + r0, a, e1);
  }
}

}  // namespace bimslam::scenes::internal
