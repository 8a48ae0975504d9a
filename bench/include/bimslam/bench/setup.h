// The first stage of a simulated scenario: the building as planned, the scene as built and the
// walk through it, and the settings the frames are rendered with. `bimslam run`, `detect`,
// `walk-stats`, `sim export` and `sim render` all start here, from the same scenario file.
#pragma once

#include <cstdint>

#include "bimslam/bench/scenario.h"
#include "bimslam/bim/model.h"
#include "bimslam/scenes/scene.h"
#include "bimslam/sim/dataset_writer.h"
#include "bimslam/sim/renderer.h"
#include "bimslam/sim/trajectory.h"

namespace bimslam::bench {

struct SimulatedSetup {
  bim::Model plan;
  scenes::Scene scene;
  sim::Trajectory trajectory;
};

// The plan (a preset's generated layout, or a storey of the BIM), the scene built from it at the
// scenario's stage, and the walk. Throws InputError naming the scenario for init walls or spaces
// the building does not have.
SimulatedSetup BuildSimulated(const Scenario& s);

// How the scenario's frames are rendered: its sensor and motion blur.
sim::RenderOptions RenderOptionsOf(const Scenario& s);

// The sensor-noise seed of run `run` of the scenario: s.seed + run (the building and walk stay).
std::uint64_t RunSeed(const Scenario& s, int run);

// The frames of run `run` of the scenario, as a run gives them to the SLAM: noise seed
// RunSeed, the scenario's timing and rendering.
sim::ExportSettings ExportSettingsOf(const Scenario& s, int run);

}  // namespace bimslam::bench
