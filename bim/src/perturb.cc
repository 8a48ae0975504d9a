#include "bimslam/bim/perturb.h"

#include <Eigen/Geometry>
#include <cassert>
#include <cmath>
#include <numeric>

#include "bimslam/core/random.h"

namespace bimslam::bim {
namespace {

WallPerturbation& RecordFor(Model* model, const std::string& id) {
  for (WallPerturbation& p : model->perturbation) {
    if (p.id == id) return p;
  }
  model->perturbation.push_back({id});
  return model->perturbation.back();
}

}  // namespace

Wall Moved(const Wall& wall, double offset, double angle) {
  Wall w = wall;
  w.start += offset * w.normal;
  w.end += offset * w.normal;
  const Eigen::Vector3d pivot = 0.5 * (w.start + w.end);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  w.start = pivot + R * (w.start - pivot);
  w.end = pivot + R * (w.end - pivot);
  w.normal = Wall::NormalFor(w.start, w.end);
  return w;
}

Model Omit(const Model& model, double fraction, std::uint64_t seed) {
  assert(fraction >= 0.0 && fraction <= 1.0);
  const size_t n = model.walls.size();
  const size_t count = static_cast<size_t>(std::llround(fraction * static_cast<double>(n)));
  // Partial Fisher-Yates: the first `count` entries become a uniform random subset.
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  Rng rng(seed);
  for (size_t i = 0; i < count; ++i) {
    std::swap(order[i], order[i + UniformIndex(rng, n - i)]);
  }
  std::vector<bool> omit(n, false);
  for (size_t i = 0; i < count; ++i) omit[order[i]] = true;

  Model result = model;
  result.walls.clear();
  for (size_t i = 0; i < n; ++i) {
    if (omit[i]) {
      RecordFor(&result, model.walls[i].id).omitted = true;
    } else {
      RecordFor(&result, model.walls[i].id);
      result.walls.push_back(model.walls[i]);
    }
  }
  return result;
}

Model Deviate(const Model& model, double max_offset_m, double max_angle_rad, std::uint64_t seed) {
  assert(max_offset_m >= 0.0 && max_angle_rad >= 0.0);
  Model result = model;
  Rng rng(seed);
  for (Wall& wall : result.walls) {
    const double offset = UniformReal(rng, 0.0, max_offset_m) * RandomSign(rng);
    const double angle = UniformReal(rng, 0.0, max_angle_rad) * RandomSign(rng);
    wall = Moved(wall, offset, angle);
    WallPerturbation& record = RecordFor(&result, wall.id);
    record.offset += offset;
    record.angle += angle;
  }
  return result;
}

}  // namespace bimslam::bim
