// `bimslam bim ...`: inspect, convert, draw and perturb BIM models.
#pragma once

#include <CLI/CLI.hpp>

namespace bimslam::cli {

void AddBimCommands(CLI::App& app);

}  // namespace bimslam::cli
