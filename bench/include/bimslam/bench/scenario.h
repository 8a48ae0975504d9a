// A benchmark scenario: the building and how it was built, the walk, the sensor, the BIM prior
// handed to the SLAM, the SLAM mode and how many runs. Schema in scenarios/README.md.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bimslam/bim/perturb.h"
#include "bimslam/scenes/builder.h"
#include "bimslam/sim/d435i_profile.h"
#include "bimslam/sim/frame_source.h"
#include "bimslam/sim/trajectory.h"
#include "bimslam/slam/options.h"

namespace bimslam::bench {

struct Scenario {
  std::string source;  // file
  std::string name;
  // building
  std::string preset, bim, storey;
  std::optional<scenes::Stage> stage;
  scenes::SceneOptions as_built;  // stage and seed are filled from the scenario
  // trajectory
  std::vector<Eigen::Vector2d> waypoints;
  std::vector<std::string> spaces;  // without waypoints: walk through only these spaces (names)
  double path_length_m = 0.0;
  double duration_s = 0.0;
  sim::WalkOptions walk;
  sim::StreamTiming timing;
  // sensor
  sim::SensorProfile sensor = sim::NamedProfile("d435i-640");
  int motion_blur_samples = 1;  // render: colour samples over the exposure (1: none)
  // the prior given to the SLAM
  double prior_omit = 0.0;
  bim::DeviationLevel prior_deviation{0.0, 0.0};
  std::uint64_t prior_seed = 1;
  std::vector<std::string> init_walls;  // two perpendicular BIM wall ids
  // SLAM
  std::string mode = "opencv-odometry";
  slam::SystemOptions slam;  // for the SLAM modes; the peers have none
  int runs = 1;
  std::uint64_t seed = 1;
};

// Strict: unknown keys and wrong types are InputErrors naming the file, line and key.
// `overrides` are "key.path=value" strings applied to the YAML before it is read.
Scenario ParseScenario(const std::string& text, const std::string& source_name,
                       const std::vector<std::string>& overrides = {});
Scenario LoadScenario(const std::string& path, const std::vector<std::string>& overrides = {});

// The `slam:` options other than the mode as YAML text ("extractor: {...}" etc.), every field
// written; ParseScenario reads it back to the same options.
std::string SlamOptionsYaml(const slam::SystemOptions& options);

// One SLAM option as the scenario schema spells it: its key below `slam:` (dotted, as `--set
// slam.KEY=...` takes it), its type in words ("a number", "geometric, network or oracle") and its
// value in the options, as the YAML writes it. Every option, in the order of the structs.
struct SlamOptionField {
  std::string key, type, value;
};
std::vector<SlamOptionField> SlamOptionFields(const slam::SystemOptions& options);

// The table of every SLAM option with its type and default (Markdown), as scenarios/README.md
// holds it: `bimslam options` prints it.
std::string SlamOptionsMarkdown();

}  // namespace bimslam::bench
