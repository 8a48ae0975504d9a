// `bimslam sim ...`: export simulated datasets and render quick looks.
#pragma once

#include <CLI/CLI.hpp>

namespace bimslam::cli {

void AddSimCommands(CLI::App& app);

}  // namespace bimslam::cli
