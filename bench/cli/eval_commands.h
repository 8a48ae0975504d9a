// `bimslam eval`: an evo-compatible ATE / RPE tool on TUM trajectory files.
#pragma once

#include <CLI/CLI.hpp>

namespace bimslam::cli {

void AddEvalCommand(CLI::App& app);

}  // namespace bimslam::cli
