// `bimslam run`: scenarios through modes and peers, with per-run outputs and summary tables.
#pragma once

#include <CLI/CLI.hpp>

namespace bimslam::cli {

void AddRunCommand(CLI::App& app);
// `bimslam detect`: the wall detector alone on simulated frames, scored against the labels.
void AddDetectCommand(CLI::App& app);
// `bimslam options`: every SLAM option key with its type and default.
void AddOptionsCommand(CLI::App& app);

}  // namespace bimslam::cli
