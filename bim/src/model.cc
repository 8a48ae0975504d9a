#include "bimslam/bim/model.h"

#include <set>

namespace bimslam::bim {

const Wall* Model::FindWall(const std::string& id) const {
  const auto index = WallIndex(id);
  return index ? &walls[*index] : nullptr;
}

std::optional<size_t> Model::WallIndex(const std::string& id) const {
  for (size_t i = 0; i < walls.size(); ++i) {
    if (walls[i].id == id) return i;
  }
  return std::nullopt;
}

const Storey* Model::FindStorey(const std::string& id) const {
  for (const Storey& storey : storeys) {
    if (storey.id == id) return &storey;
  }
  return nullptr;
}

Eigen::AlignedBox3d Model::BoundingBox() const {
  Eigen::AlignedBox3d box;
  for (const Wall& wall : walls) {
    const Eigen::Vector3d half = 0.5 * wall.thickness * wall.normal;
    for (const Eigen::Vector3d& p : {wall.start, wall.end}) {
      for (double side : {-1.0, 1.0}) {
        const Eigen::Vector3d corner = p + side * half;
        box.extend(corner);
        box.extend(corner + Eigen::Vector3d(0.0, 0.0, wall.height));
      }
    }
  }
  return box;
}

std::optional<std::string> Model::ResolveStorey(const std::string& id_or_name) const {
  for (const Storey& s : storeys) {
    if (s.id == id_or_name || s.name == id_or_name) return s.id;
  }
  for (const Wall& w : walls) {
    if (w.storey == id_or_name) return w.storey;
  }
  return std::nullopt;
}

Model Model::OnlyStorey(const std::string& storey_id) const {
  Model result = *this;
  if (storey_id.empty()) return result;
  result.walls.clear();
  for (const Wall& wall : walls) {
    if (wall.storey == storey_id) result.walls.push_back(wall);
  }
  return result;
}

std::vector<std::string> Model::Validate() const {
  std::vector<std::string> problems;
  std::set<std::string> seen;
  for (const Wall& wall : walls) {
    for (std::string& p : wall.Validate()) problems.push_back(std::move(p));
    if (!seen.insert(wall.id).second) problems.push_back("duplicate wall id '" + wall.id + "'");
  }
  return problems;
}

}  // namespace bimslam::bim
