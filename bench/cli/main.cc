// bimslam: the command-line entry point. Every subcommand reports bad input as one line
// "bimslam: error: FILE[:LINE][: key 'K']: what is wrong" and exits with status 2.
#include <CLI/CLI.hpp>

#include <iostream>

#include "bim_commands.h"
#include "eval_commands.h"
#include "replay_commands.h"
#include "run_commands.h"
#include "scene_commands.h"
#include "sim_commands.h"
#include "stats_commands.h"
#include "sweep_commands.h"
#include "bimslam/core/input_error.h"

int main(int argc, char** argv) {
  CLI::App app{"bimslam: BIM-informed RGB-D SLAM and its simulation benchmark"};
  app.set_version_flag("--version", std::string("bimslam ") + BIMSLAM_VERSION);
  app.require_subcommand(1);
  bimslam::cli::AddBimCommands(app);
  bimslam::cli::AddSceneCommands(app);
  bimslam::cli::AddSimCommands(app);
  bimslam::cli::AddEvalCommand(app);
  bimslam::cli::AddReplayCommand(app);
  bimslam::cli::AddRunCommand(app);
  bimslam::cli::AddDetectCommand(app);
  bimslam::cli::AddOptionsCommand(app);
  bimslam::cli::AddStatsCommand(app);
  bimslam::cli::AddSweepCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const bimslam::InputError& e) {
    std::cerr << "bimslam: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "bimslam: internal error: " << e.what() << "\n";
    return 3;
  }
  return 0;
}
