// The small scenario the simulator needs until the benchmark's full scenario schema exists:
// which building, stage and seed, which sensor, and how to walk.
//
//   preset: cs1            # or  bim: path/to/model.ifc  (with optional storey: NAME)
//   stage: cs-early        # optional: the preset's own stage
//   seed: 1
//   sensor: d435i-640      # a profile name, or a mapping {base: NAME, depth: {...}, ...}
//   walk: {peak_speed: 0.4, look_amplitude: 0.3}   # optional WalkOptions fields (also pause_s,
//                                                   # corner_cut_m and seed, see trajectory.h)
//   duration_s: 20         # optional: stop the walk after this long
//   waypoints: [[1, 1], [4, 1], [4, 3]]   # optional floor points (m); default: every space
//   spaces: [corridor, room 2]            # optional, without waypoints: only these spaces
//   path_length_m: 90      # optional: walk exactly this far, in duration_s (e.g. 90 m in 670 s)
//   timing: {jitter_sigma_s: 0.0005, drop_probability: 0.01}   # optional, see StreamTiming
//   motion_blur_samples: 3 # optional, 1 = none
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "bimslam/bim/model.h"
#include "bimslam/scenes/scene.h"
#include "bimslam/sim/d435i_profile.h"
#include "bimslam/sim/frame_source.h"
#include "bimslam/sim/trajectory.h"

namespace bimslam::sim {

struct SimScenario {
  std::string source;  // the YAML file
  std::string preset;
  std::string bim;
  std::string storey;
  std::optional<scenes::Stage> stage;
  std::uint64_t seed = 1;
  SensorProfile sensor = NamedProfile("d435i-640");
  WalkOptions walk;
  double duration_s = 0.0;  // 0: the whole walk
  double path_length_m = 0.0;  // > 0: the walk is exactly this long and lasts duration_s
  std::vector<Eigen::Vector2d> waypoints;
  std::vector<std::string> spaces;  // without waypoints: walk through only these (names)
  StreamTiming timing;
  int motion_blur_samples = 1;
};

// Strict: unknown keys and wrong types are errors naming the file, line and key.
SimScenario ParseSimScenario(const std::string& text, const std::string& source_name);
SimScenario LoadSimScenario(const std::string& path);

// A building to simulate: a preset's generated plan (seeded) with its spaces and stage, or one
// storey of a BIM file (the one named, else the lowest storey that has walls). Shared by
// `scene build`, the simulator's scenarios and the benchmark's.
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
Trajectory WalkScene(const scenes::Scene& scene, const std::vector<Eigen::Vector2d>& waypoints,
                     const WalkOptions& walk, double path_length_m, double duration_s,
                     const std::vector<std::string>& spaces = {});

// The scene and walk of a scenario (the walk truncated to duration_s).
struct SimSetup {
  scenes::Scene scene;
  Trajectory trajectory;
};
SimSetup BuildSimSetup(const SimScenario& scenario);

}  // namespace bimslam::sim
