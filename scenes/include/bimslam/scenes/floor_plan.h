// Procedural floor plans: a rectangular storey with a corridor along one long side and rooms
// off it, as offices and sites under construction are laid out; every space has a door, the
// corridor an entrance. The result is an ordinary bim::Model (plus the spaces), so everything
// downstream treats it exactly like a BIM loaded from IFC.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bimslam/bim/model.h"
#include "bimslam/scenes/scene.h"

namespace bimslam::scenes {

struct FloorPlanOptions {
  double area_m2 = 100.0;      // footprint (wall centre lines)
  int spaces = 4;              // rooms + corridor
  int walls = 13;              // target wall count (BIM wall segments)
  double storey_height = 0.0;  // 0: drawn from [2.6, 3.2] m
  std::uint64_t seed = 1;
  std::vector<std::string> Validate() const;
};

struct FloorPlan {
  bim::Model model;
  std::vector<Space> spaces;
};

// Throws InputError when the request cannot be met (e.g. rooms would be under 2.5 m across).
FloorPlan GenerateFloorPlan(const FloorPlanOptions& options);

struct Preset {
  std::string name;
  FloorPlanOptions plan;
  Stage stage;
  std::string description;
};

// The paper's five environments (Table "Summary of evaluation sequences").
const std::vector<Preset>& Presets();
// Throws InputError naming the known presets for an unknown name.
const Preset& FindPreset(const std::string& name);

}  // namespace bimslam::scenes
