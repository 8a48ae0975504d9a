// `bimslam replay`: a recorded dataset through an odometry mode or peer, scored against its
// ground truth.
#pragma once

#include <CLI/CLI.hpp>

namespace bimslam::cli {

void AddReplayCommand(CLI::App& app);

}  // namespace bimslam::cli
