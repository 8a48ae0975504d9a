#include "bimslam/bench/setup.h"

#include <algorithm>

#include "bimslam/core/input_error.h"
#include "bimslam/scenes/builder.h"
#include "bimslam/sim/building.h"

namespace bimslam::bench {

SimulatedSetup BuildSimulated(const Scenario& s) {
  sim::Building building = sim::LoadBuilding(s.preset, s.bim, s.storey, s.seed, s.source);
  for (const std::string& id : s.init_walls) {
    if (!building.plan.FindWall(id)) throw InputError(s.source, "no wall '" + id + "' in the plan", 0, "init_walls");
  }
  for (const std::string& name : s.spaces) {
    const bool known = std::any_of(building.spaces.begin(), building.spaces.end(),
                                   [&](const scenes::Space& space) { return space.name == name; });
    if (!known) {
      std::string names;
      for (const scenes::Space& space : building.spaces) names += (names.empty() ? "" : ", ") + space.name;
      throw InputError(s.source,
                       "no space '" + name + "' in the building (spaces: " + (names.empty() ? "none" : names) + ")", 0,
                       "trajectory.spaces");
    }
  }
  scenes::SceneOptions options = s.as_built;
  options.seed = s.seed;
  options.stage = s.stage.value_or(building.stage);
  scenes::Scene scene = scenes::BuildScene(building.plan, building.spaces, options);
  sim::Trajectory trajectory = sim::WalkScene(scene, s.waypoints, s.walk, s.path_length_m, s.duration_s, s.spaces);
  return {std::move(building.plan), std::move(scene), std::move(trajectory)};
}

sim::RenderOptions RenderOptionsOf(const Scenario& s) {
  sim::RenderOptions options;
  options.profile = s.sensor;
  options.motion_blur_samples = s.motion_blur_samples;
  return options;
}

std::uint64_t RunSeed(const Scenario& s, int run) { return s.seed + static_cast<std::uint64_t>(run); }

sim::ExportSettings ExportSettingsOf(const Scenario& s, int run) {
  sim::ExportSettings settings;
  settings.sensor = s.sensor;
  settings.seed = RunSeed(s, run);
  settings.timing = s.timing;
  settings.motion_blur_samples = s.motion_blur_samples;
  return settings;
}

}  // namespace bimslam::bench
