// `bimslam run`: scenarios through modes and peers, with per-run outputs and summary tables.
#pragma once

#include <CLI/CLI.hpp>

namespace bimslam::cli {

void AddRunCommand(CLI::App& app);

}  // namespace bimslam::cli
