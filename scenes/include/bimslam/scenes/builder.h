// Builds the as-built scene of one storey from a BIM (generated or loaded): walls as closed
// solids with their openings cut, slabs, the construction stage's finishes and clutter,
// as-built deviations, and lights. Deterministic: the same plan, options and seed give the same
// scene bit for bit.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bimslam/bim/model.h"
#include "bimslam/scenes/scene.h"

namespace bimslam::scenes {

struct WallDeviation {
  std::string id;
  double offset_m = 0.0;
  double angle_rad = 0.0;
};

struct SceneOptions {
  Stage stage = Stage::kFinished;
  std::uint64_t seed = 1;
  // Every wall is off by U[-max, max] in offset and angle: construction tolerance.
  double tolerance_offset_m = 0.01;
  double tolerance_angle_rad = 0.3 * 3.14159265358979323846 / 180.0;
  std::vector<WallDeviation> deviations;  // added to the tolerance for these walls
  std::vector<std::string> not_built;     // wall ids
  double not_built_fraction = 0.0;        // of the remaining walls, chosen at random
  std::vector<std::string> partial;       // wall ids built only in part
  double partial_fraction = 0.0;
  double clutter_density = 1.0;  // 0: bare walls and slabs only
  std::vector<std::string> Validate() const;
};

// Throws InputError for a plan with no walls, unknown wall ids or invalid options.
Scene BuildScene(const bim::Model& plan, const std::vector<Space>& spaces, const SceneOptions& options);

}  // namespace bimslam::scenes
