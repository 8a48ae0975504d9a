// `bimslam walk-stats`: walk, view and texture statistics of simulated scenarios and real
// recordings, side by side.
#pragma once

#include <CLI/CLI.hpp>

namespace bimslam::cli {

void AddStatsCommand(CLI::App& app);

}  // namespace bimslam::cli
