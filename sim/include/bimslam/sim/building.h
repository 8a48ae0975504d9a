// The building and the walk of a simulated sequence, shared by `scene build` and the benchmark's
// scenarios (whose schema, in bench/, is the one scenario file every command reads).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "bimslam/bim/model.h"
#include "bimslam/scenes/scene.h"
#include "bimslam/sim/trajectory.h"

namespace bimslam::sim {

// A building to simulate: a preset's generated plan (seeded) with its spaces and stage, or one
// storey of a BIM file (the one named, else the lowest storey that has walls). Shared by
// `scene build` and the benchmark's scenarios.
struct Building {
  bim::Model plan;
  std::vector<scenes::Space> spaces;
  scenes::Stage stage = scenes::Stage::kFinished;
  std::string storey;  // the storey chosen from a multi-storey BIM (its name, else id); else empty
};
// Exactly one of preset and bim_path; source names the scenario file (or option) in errors.
Building LoadBuilding(const std::string& preset, const std::string& bim_path, const std::string& storey,
                      std::uint64_t seed, const std::string& source);

// The walk of a scene: waypoints (floor x, y) if given, else through every space (or only the
// named `spaces`) and their doors, else (a BIM without spaces) across the footprint's diagonal; exactly path_length_m long in
// duration_s when a length is given, else cut at duration_s (0: whole). The walk keeps its
// corners clear of the scene's walls and looks around at them.
Trajectory WalkScene(const scenes::Scene& scene, const std::vector<Eigen::Vector2d>& waypoints, const WalkOptions& walk,
                     double path_length_m, double duration_s, const std::vector<std::string>& spaces = {});

}  // namespace bimslam::sim
