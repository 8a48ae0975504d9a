#include "stats_commands.h"

#include <cstdio>
#include <filesystem>
#include <memory>

#include "bimslam/bench/runner.h"
#include "bimslam/bench/scenario.h"
#include "bimslam/bench/walk_stats.h"
#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"
#include "bimslam/core/trajectory_io.h"
#include "bimslam/sim/frame_source.h"
#include "progress.h"

namespace bimslam::cli {
namespace {

struct StatsArgs {
  std::vector<std::string> inputs, overrides;
  size_t every = 15;
  double window_s = 0.5;
  int features = 0;  // 0: the SLAM's default
  std::string out;
  int threads = 2;
};

// "tum:DIR[:camera]", "icl:DIR", "trajectory:FILE" or a scenario YAML.
bench::WalkStats MeasureInput(const std::string& input, const StatsArgs& args, const sim::EmbreeDevice& device,
                              const sim::WorkerPool& pool) {
  bench::WalkStatsOptions options;
  options.window_s = args.window_s;
  slam::ExtractorOptions orb;  // the SLAM's defaults, as the replays of recordings use them
  if (args.features > 0) orb.features = args.features;
  const auto colon = input.find(':');
  const std::string kind = colon == std::string::npos ? "" : input.substr(0, colon);
  std::string path = colon == std::string::npos ? input : input.substr(colon + 1);
  if (kind == "tum") {
    std::string camera = "tum-fr1";
    if (const auto c = path.find(':'); c != std::string::npos) {
      camera = path.substr(c + 1);
      path = path.substr(0, c);
    }
    sim::TumSource source(path, sim::CameraPreset(camera), sim::CameraPresetDepthFactor(camera));
    const std::string gt = (std::filesystem::path(path) / "groundtruth.txt").string();
    const StampedTrajectory poses = std::filesystem::exists(gt) ? ReadTumTrajectory(gt) : StampedTrajectory{};
    return bench::MeasureSource(std::filesystem::path(path).filename().string(), source, args.every, poses, options,
                                orb);
  }
  if (kind == "icl") {
    sim::IclSource source(path);
    // Its ground truth's "timestamps" are frame indices at 30 Hz.
    StampedTrajectory poses;
    const std::string gt = (std::filesystem::path(path) / "groundtruth.txt").string();
    if (std::filesystem::exists(gt)) {
      for (StampedPose p : ReadTumTrajectory(gt)) {
        p.t_ns /= 30;
        poses.push_back(p);
      }
    }
    return bench::MeasureSource(std::filesystem::path(path).filename().string(), source, args.every, poses, options,
                                orb);
  }
  if (kind == "trajectory") {
    bench::WalkStatsCollector collector(std::filesystem::path(path).stem().string(), options);
    collector.SetPoses(ReadTumTrajectory(path));
    return collector.Finish();
  }
  if (!kind.empty())
    throw InputError(input, "unknown input kind '" + kind + "' (tum:, icl:, trajectory: or a scenario YAML)");
  bench::Scenario s = bench::LoadScenario(path, args.overrides);
  if (args.features > 0) s.slam.extractor.features = args.features;
  ProgressReport progress(s.name + " walk statistics");
  bench::WalkStats stats = bench::MeasureScenarioWalk(s, args.every, device, pool, options, std::ref(progress));
  stats.name = s.name;
  return stats;
}

void Stats(const StatsArgs& args) {
  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(args.threads);
  std::vector<bench::WalkStats> stats;
  for (const std::string& input : args.inputs) stats.push_back(MeasureInput(input, args, device, pool));
  std::printf("%s", bench::WalkStatsMarkdown(stats).c_str());
  if (!args.out.empty()) {
    std::filesystem::create_directories(args.out);
    WriteFileAtomically((std::filesystem::path(args.out) / "walk_stats.json").string(), bench::WalkStatsJson(stats));
    WriteFileAtomically((std::filesystem::path(args.out) / "walk_stats.md").string(), bench::WalkStatsMarkdown(stats));
    for (const bench::WalkStats& s : stats) {
      if (s.views.empty()) continue;
      WriteFileAtomically((std::filesystem::path(args.out) / (s.name + ".frames.csv")).string(),
                          bench::WalkFramesCsv(s));
    }
  }
}

}  // namespace

void AddStatsCommand(CLI::App& app) {
  auto args = std::make_shared<StatsArgs>();
  CLI::App* stats = app.add_subcommand(
      "walk-stats",
      "How hard a walk is, against real recordings: angular rate, speed, the distance to the surface "
      "faced, the share of the view its largest plane fills, ORB keypoints per frame and on vertical planes");
  stats
      ->add_option("inputs", args->inputs,
                   "Scenario YAML files, recordings as tum:DIR[:camera] or icl:DIR, or ground truth alone as "
                   "trajectory:FILE (TUM format; motion only)")
      ->required();
  stats->add_option("--every", args->every, "View and texture on every N-th frame (default 15)")
      ->check(CLI::PositiveNumber);
  stats
      ->add_option("--window", args->window_s, "Angular rate and speed over windows of this many seconds (default 0.5)")
      ->check(CLI::PositiveNumber);
  stats
      ->add_option("--features", args->features,
                   "ORB keypoints at most per frame (default: the SLAM's, 1000; a scenario's slam.extractor.features)")
      ->check(CLI::PositiveNumber);
  stats->add_option("--set", args->overrides, "Override a scenario field: key.path=value (repeatable)");
  stats->add_option(
      "--out", args->out,
      "Write walk_stats.json, walk_stats.md and per source NAME.frames.csv (one line per measured frame) here");
  stats->add_option("--threads", args->threads, "Render threads")->check(CLI::PositiveNumber);
  stats->callback([args] { Stats(*args); });
}

}  // namespace bimslam::cli
