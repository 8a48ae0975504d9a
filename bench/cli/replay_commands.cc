#include "replay_commands.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "bimslam/bench/eval.h"
#include "bimslam/bench/peers.h"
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
  StampedTrajectory estimate, truth;
  size_t frames = 0;
  std::optional<Pose> first_truth;
  const auto start = std::chrono::steady_clock::now();
  while (auto f = source->Next()) {
    if (args.frames && frames >= args.frames) break;
    ++frames;
    const std::optional<Pose> pose = peer->Track(f->frame);
    if (f->T_w_c) {
      if (!first_truth) first_truth = f->T_w_c;
      truth.push_back({f->frame.t_ns, *f->T_w_c});
    }
    // Odometry starts at the identity: express it in the ground truth's frame from the first
    // frame on, so that trajectories overlay; ATE aligns anyway.
    if (pose) estimate.push_back({f->frame.t_ns, first_truth ? *first_truth * *pose : *pose});
    std::fprintf(stderr, "\rframe %zu/%zu", frames, source->size());
  }
  std::fprintf(stderr, "\n");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  nlohmann::json metrics = {{"version", BIMSLAM_VERSION},
                            {"scenario", args.input},
                            {"mode", args.mode},
                            {"frames", frames},
                            {"tracked_fraction", bench::TrackedFraction(estimate.size(), frames)},
                            {"runtime", {{"fps", frames / std::max(seconds, 1e-9)}}}};
  if (truth.size() >= 3 && estimate.size() >= 3) {
    const bench::AteResult ate = bench::ComputeAte(truth, estimate);
    metrics["ate_rmse_m"] = ate.stats.rmse;
    try {
      metrics["rpe_m_per_m"] = bench::ComputeRpe(truth, estimate, 1.0, bench::RpeUnit::kMetres).rmse;
    } catch (const InputError&) {
      metrics["rpe_m_per_m"] = nullptr;  // walked less than a metre
    }
  } else {
    metrics["ate_rmse_m"] = nullptr;  // no ground truth
  }
  if (!args.out.empty()) {
    std::filesystem::create_directories(args.out);
    WriteTumTrajectory((std::filesystem::path(args.out) / "trajectory.tum").string(), estimate);
    if (!truth.empty()) WriteTumTrajectory((std::filesystem::path(args.out) / "groundtruth.tum").string(), truth);
    WriteFileAtomically((std::filesystem::path(args.out) / "metrics.json").string(), metrics.dump(2) + "\n");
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
