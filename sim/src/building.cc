#include "bimslam/sim/building.h"

#include <cmath>

#include "bimslam/bim/io.h"
#include "bimslam/core/input_error.h"
#include "bimslam/scenes/builder.h"
#include "bimslam/scenes/floor_plan.h"

namespace bimslam::sim {

Building LoadBuilding(const std::string& preset_name, const std::string& bim_path, const std::string& storey,
                      std::uint64_t seed, const std::string& source) {
  Building b;
  if (!preset_name.empty()) {
    const scenes::Preset& preset = scenes::FindPreset(preset_name);
    scenes::FloorPlanOptions plan_options = preset.plan;
    plan_options.seed = preset.plan.seed * 1000003ull + seed;  // the scenario's seed varies the layout
    scenes::FloorPlan floor_plan = scenes::GenerateFloorPlan(plan_options);
    b.plan = std::move(floor_plan.model);
    b.plan.source = "preset:" + preset.name;
    b.spaces = std::move(floor_plan.spaces);
    b.stage = preset.stage;
    return b;
  }
  const bim::Model model = bim::LoadModel(bim_path);
  if (!storey.empty()) {
    const auto id = model.ResolveStorey(storey);
    if (!id) throw InputError(source, "no storey '" + storey + "' in " + bim_path, 0, "storey");
    b.plan = model.OnlyStorey(*id);
    b.storey = storey;
    return b;
  }
  // One storey at a time: the lowest that has walls (storeys are sorted by elevation).
  for (const bim::Storey& s : model.storeys) {
    bim::Model one = model.OnlyStorey(s.id);
    if (one.walls.empty()) continue;
    if (model.storeys.size() > 1) b.storey = s.name.empty() ? s.id : s.name;
    b.plan = std::move(one);
    return b;
  }
  b.plan = model;  // no storeys: the whole model
  return b;
}

Trajectory WalkScene(const scenes::Scene& scene, const std::vector<Eigen::Vector2d>& waypoints, const WalkOptions& walk,
                     double path_length_m, double duration_s, const std::vector<std::string>& spaces) {
  std::vector<Eigen::Vector3d> points;
  const double floor_z = scene.plan.walls.front().base_elevation();
  if (!waypoints.empty()) {
    for (const Eigen::Vector2d& w : waypoints) points.emplace_back(w.x(), w.y(), floor_z);
  } else if (!scene.spaces.empty()) {
    points = WalkThroughSpaces(scene, spaces);
  } else {
    const Eigen::AlignedBox3d box = scene.plan.BoundingBox();
    points = {Eigen::Vector3d(box.min().x() + 1, box.min().y() + 1, floor_z),
              Eigen::Vector3d(box.max().x() - 1, box.max().y() - 1, floor_z)};
  }
  return path_length_m > 0.0 ? Trajectory::WalkFor(points, walk, path_length_m, duration_s, 0, &scene)
                             : Trajectory::Walk(points, walk, 0, duration_s, &scene);
}

}  // namespace bimslam::sim
