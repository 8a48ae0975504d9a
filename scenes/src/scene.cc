#include "bimslam/scenes/scene.h"

#include <string>

namespace bimslam::scenes {

std::string TexturesProblem(const Material& m) {
  const size_t n = m.textures.size();
  if (n == 0 || (n & (n - 1)) != 0) return std::to_string(n) + " textures, not a power of two";
  for (const Image<Rgb8>& t : m.textures) {
    if (t.width() != t.height() || t.width() != m.textures.front().width()) {
      return "its textures are not all square and of one size";
    }
  }
  return "";
}

double Mesh::Area() const {
  double area = 0.0;
  for (const auto& t : triangles) {
    const Eigen::Vector3d a = positions[t[0]].cast<double>(), b = positions[t[1]].cast<double>(),
                          c = positions[t[2]].cast<double>();
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  return area;
}

size_t Scene::TriangleCount() const {
  size_t count = 0;
  for (const Mesh& m : meshes) count += m.triangles.size();
  return count;
}

double Scene::FloorArea() const {
  // Gross floor area: the box of the walls' centre lines (exact for rectangular footprints).
  Eigen::AlignedBox2d box;
  for (const bim::Wall& w : plan.walls) {
    box.extend(w.start.head<2>());
    box.extend(w.end.head<2>());
  }
  return box.isEmpty() ? 0.0 : box.sizes().prod();
}

}  // namespace bimslam::scenes
