// `bimslam scene ...`: build as-built scenes from presets or BIMs, and inspect them.
#pragma once

#include <CLI/CLI.hpp>

namespace bimslam::cli {

void AddSceneCommands(CLI::App& app);

}  // namespace bimslam::cli
