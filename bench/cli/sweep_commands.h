// `bimslam sweep`, `bimslam sweep-cell` and `bimslam report`.
#pragma once

#include <CLI/CLI.hpp>

namespace bimslam::cli {

void AddSweepCommands(CLI::App& app);

}  // namespace bimslam::cli
