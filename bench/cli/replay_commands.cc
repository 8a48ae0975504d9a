#include "replay_commands.h"

#include <cstdio>
#include <filesystem>
#include <memory>

#include "bimslam/bench/eval.h"
#include "bimslam/bench/metrics.h"
#include "bimslam/bench/overview.h"
#include "bimslam/bench/peers.h"
#include "bimslam/bench/point_cloud_io.h"
#include "bimslam/bench/runner.h"
#include "bimslam/bench/slam_mode.h"
#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"
#include "bimslam/core/trajectory_io.h"
#include "bimslam/sim/bag_source.h"
#include "bimslam/sim/export_source.h"
#include "bimslam/sim/frame_source.h"

namespace bimslam::cli {
namespace {

struct ReplayArgs {
  std::string input, format = "tum", camera, mode = "open3d-odometry", out;
  size_t frames = 0;
  double depth_factor = 0.0;  // 0: the camera preset's
  bool gravity_from_truth = false;
};

std::unique_ptr<sim::FrameSource> OpenSource(const ReplayArgs& a) {
  if (a.format == "tum") {
    const std::string camera = a.camera.empty() ? "tum-fr1" : a.camera;
    return std::make_unique<sim::TumSource>(
        a.input, sim::CameraPreset(camera),
        a.depth_factor > 0.0 ? a.depth_factor : sim::CameraPresetDepthFactor(camera), 0.02,
        sim::CameraPresetDepthNoise(camera));
  }
  if (a.format == "icl") return std::make_unique<sim::IclSource>(a.input);
  if (a.format == "bimslam") {
    // An export says what it is: its own calibration.yaml gives the camera and depth factor.
    if (!a.camera.empty()) throw InputError(a.input, "an export's camera is its calibration.yaml's", 0, "--camera");
    if (a.depth_factor > 0.0) {
      throw InputError(a.input, "an export's depth factor is its calibration.yaml's", 0, "--depth-factor");
    }
    return std::make_unique<sim::ExportSource>(a.input);
  }
  if (a.format == "bag") return std::make_unique<sim::BagSource>(a.input);
  throw InputError("", "unknown format '" + a.format + "' (tum, icl, bimslam, bag)", 0, "--format");
}

void Run(const ReplayArgs& args) {
  auto source = OpenSource(args);
  const bench::SlamMode* slam = nullptr;
  slam::SystemOptions options;
  if (const std::optional<double> k = source->depth_noise_at_1m()) options.SetDepthNoise(*k);
  const std::unique_ptr<bench::Peer> peer = bench::MakePeer(args.mode, source->camera(), options, nullptr, &slam);
  const bench::PeerRun run = bench::RunPeer(
      *source, *peer, args.frames,
      [](size_t done, size_t total) { std::fprintf(stderr, "\rframe %zu/%zu", done, total); }, {},
      args.gravity_from_truth);
  std::fprintf(stderr, "\n");
  bench::RunResult scores;
  scores.scenario = args.input;
  scores.mode = args.mode;
  const std::optional<bench::AteResult> ate = bench::Score(run, &scores);  // nullopt: no ground truth
  for (size_t i = 1; i < run.truth.size(); ++i) {
    scores.path_length_m += (run.truth[i].T_w_c.translation() - run.truth[i - 1].T_w_c.translation()).norm();
  }
  if (!run.truth.empty()) scores.duration_s = (run.truth.back().t_ns - run.truth.front().t_ns) * 1e-9;
  // A SLAM mode's map, with the anchor and alignment of its trajectory.
  std::vector<Eigen::Vector3d> map_w;
  if (slam && slam->result()) scores.gravity = slam::ToString(slam->result()->gravity);
  if (slam) {
    const Pose T_w_estimate = ate ? ate->T_reference_estimate : Pose();
    for (const Eigen::Vector3d& p : slam->MapPoints(run.anchor.value_or(Pose()))) {
      map_w.push_back(T_w_estimate * p);
    }
  }
  if (!args.out.empty()) {
    const std::filesystem::path out(args.out);
    std::filesystem::create_directories(out);
    WriteTumTrajectory((out / "trajectory.tum").string(), run.estimate);
    if (!run.truth.empty()) WriteTumTrajectory((out / "groundtruth.tum").string(), run.truth);
    WriteFileAtomically((out / "metrics.json").string(), bench::MetricsJson(scores));
    // A recording has no scene and no BIM: the overview shows the trajectories and the map.
    bench::OverviewContent overview;
    overview.map_points = map_w;
    overview.title = args.mode + " on " + std::filesystem::path(args.input).filename().string();
    if (!run.truth.empty())
      overview.paths.push_back(bench::TrajectoryPath(run.truth, Pose(), {0, 160, 0}, "ground truth"));
    overview.paths.push_back(bench::TrajectoryPath(run.estimate, ate ? ate->T_reference_estimate : Pose(),
                                                   {220, 30, 30}, ate ? "estimate (aligned)" : "estimate"));
    bench::WriteOverview(overview, (out / "overview.png").string());
    if (slam) {
      WriteFileAtomically((out / "frames.csv").string(), slam->ReportsCsv());
      bench::WritePointCloudPly((out / "map.ply").string(), map_w);
    }
  }
  std::printf("%s on %s: %zu frames, tracked %.0f %%, ATE %s, %.1f frames/s\n", args.mode.c_str(), args.input.c_str(),
              scores.frames, 100.0 * scores.tracked_fraction,
              scores.ate_rmse_m ? (std::to_string(1000.0 * *scores.ate_rmse_m) + " mm").c_str() : "n/a", scores.fps);
}

}  // namespace

void AddReplayCommand(CLI::App& app) {
  auto args = std::make_shared<ReplayArgs>();
  CLI::App* replay = app.add_subcommand("replay", "Run a recorded dataset through a mode or peer and score it");
  replay->add_option("dataset", args->input, "Dataset folder (or .bag file)")->required();
  replay->add_option("--format", args->format,
                     "tum, icl, bimslam (our exports, with their own calibration.yaml and imu.txt) or bag");
  replay->add_option("--camera", args->camera,
                     "Camera preset of a tum folder: tum-fr1, tum-fr2, tum-fr3, icl-nuim, d435i");
  replay->add_option("--mode", args->mode,
                     "orb, walls, open3d-odometry or opencv-odometry (bim needs a BIM; recordings carry none)");
  replay->add_option("--frames", args->frames, "At most this many frames");
  replay
      ->add_option(
          "--depth-factor", args->depth_factor,
          "Depth PNG units per metre (default: the camera preset's; 5000 as TUM stores them, 5208 for tum-fr2)")
      ->check(CLI::PositiveNumber);
  replay->add_flag("--gravity-from-truth", args->gravity_from_truth,
                   "Oracle: take up from the first ground-truth attitude (z-up ground truth, as TUM's) "
                   "instead of finding it (the frames' accelerometer, the level surfaces in the depth)");
  replay->add_option("--out", args->out,
                     "Write trajectory.tum, groundtruth.tum, metrics.json, overview.png (and for SLAM modes "
                     "frames.csv, map.ply) here");
  replay->callback([args] { Run(*args); });
}

}  // namespace bimslam::cli
