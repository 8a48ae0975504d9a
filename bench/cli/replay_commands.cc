#include "replay_commands.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <memory>

#include "bimslam/bench/eval.h"
#include "bimslam/bench/peers.h"
#include "bimslam/bench/runner.h"
#include "bimslam/bench/slam_mode.h"
#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"
#include "bimslam/core/trajectory_io.h"
#include "bimslam/sim/bag_source.h"
#include "bimslam/sim/dataset_writer.h"
#include "bimslam/sim/frame_source.h"

namespace bimslam::cli {
namespace {

struct ReplayArgs {
  std::string input, format = "tum", camera, mode = "open3d-odometry", out;
  size_t frames = 0;
};

std::unique_ptr<sim::FrameSource> OpenSource(const ReplayArgs& a) {
  if (a.format == "tum") return std::make_unique<sim::TumSource>(a.input, sim::CameraPreset(a.camera.empty() ? "tum-fr1" : a.camera));
  if (a.format == "icl") return std::make_unique<sim::IclSource>(a.input);
  if (a.format == "bimslam") {
    return std::make_unique<sim::TumSource>(a.input, sim::CameraPreset(a.camera.empty() ? "d435i" : a.camera),
                                            sim::kExportDepthFactor);
  }
  if (a.format == "bag") return std::make_unique<sim::BagSource>(a.input);
  throw InputError("", "unknown format '" + a.format + "' (tum, icl, bimslam, bag)", 0, "--format");
}

void Run(const ReplayArgs& args) {
  auto source = OpenSource(args);
  auto peer = bench::MakePeer(args.mode, source->camera());
  const bench::PeerRun run = bench::RunPeer(*source, *peer, args.frames, [](size_t done, size_t total) {
    std::fprintf(stderr, "\rframe %zu/%zu", done, total);
  });
  std::fprintf(stderr, "\n");
  bench::RunResult scores;
  const bool scored = bench::Score(run, &scores).has_value();
  const size_t frames = run.frames;
  nlohmann::json metrics = {{"version", BIMSLAM_VERSION},
                            {"scenario", args.input},
                            {"mode", args.mode},
                            {"frames", frames},
                            {"tracked_fraction", scores.tracked_fraction},
                            {"runtime", {{"fps", scores.fps}}}};
  metrics["ate_rmse_m"] = scored ? nlohmann::json(*scores.ate_rmse_m) : nlohmann::json(nullptr);  // null: no ground truth
  if (scored) {
    // null: walked less than a metre
    metrics["rpe_m_per_m"] = scores.rpe_m_per_m ? nlohmann::json(*scores.rpe_m_per_m) : nlohmann::json(nullptr);
  }
  if (!args.out.empty()) {
    std::filesystem::create_directories(args.out);
    WriteTumTrajectory((std::filesystem::path(args.out) / "trajectory.tum").string(), run.estimate);
    if (!run.truth.empty()) WriteTumTrajectory((std::filesystem::path(args.out) / "groundtruth.tum").string(), run.truth);
    WriteFileAtomically((std::filesystem::path(args.out) / "metrics.json").string(), metrics.dump(2) + "\n");
    if (const auto* slam = dynamic_cast<const bench::SlamMode*>(peer.get())) {
      WriteFileAtomically((std::filesystem::path(args.out) / "frames.csv").string(), slam->ReportsCsv());
    }
  }
  std::printf("%s on %s: %zu frames, tracked %.0f %%, ATE %s, %.1f frames/s\n", args.mode.c_str(), args.input.c_str(),
              frames, 100.0 * metrics["tracked_fraction"].get<double>(),
              metrics["ate_rmse_m"].is_null() ? "n/a" : (std::to_string(1000.0 * metrics["ate_rmse_m"].get<double>()) + " mm").c_str(),
              metrics["runtime"]["fps"].get<double>());
}

}  // namespace

void AddReplayCommand(CLI::App& app) {
  auto args = std::make_shared<ReplayArgs>();
  CLI::App* replay = app.add_subcommand("replay", "Run a recorded dataset through a mode or peer and score it");
  replay->add_option("dataset", args->input, "Dataset folder (or .bag file)")->required();
  replay->add_option("--format", args->format, "tum, icl, bimslam (our exports) or bag");
  replay->add_option("--camera", args->camera, "Camera preset: tum-fr1, tum-fr2, tum-fr3, icl-nuim, d435i");
  replay->add_option("--mode", args->mode, "open3d-odometry or opencv-odometry (the SLAM modes come next)");
  replay->add_option("--frames", args->frames, "At most this many frames");
  replay->add_option("--out", args->out, "Write trajectory.tum, groundtruth.tum and metrics.json here");
  replay->callback([args] { Run(*args); });
}

}  // namespace bimslam::cli
