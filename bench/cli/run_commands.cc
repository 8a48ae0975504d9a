#include "run_commands.h"
#include "progress.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <sstream>

#include "bimslam/bench/external_peer.h"
#include "bimslam/bench/runner.h"
#include "bimslam/bench/summary.h"
#include "bimslam/bench/scenario.h"
#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"

namespace bimslam::cli {
namespace {

struct RunArgs {
  std::vector<std::string> scenarios;
  std::string modes;
  int runs = 0;
  int first_run = 0;
  std::vector<std::string> overrides;
  std::string out = "out/run";
  int threads = 2;
  bool sequences = false;
};

std::vector<std::string> SplitModes(const std::string& text) {
  std::vector<std::string> modes;
  std::stringstream s(text);
  for (std::string m; std::getline(s, m, ',');) {
    if (!m.empty()) modes.push_back(m);
  }
  return modes;
}

void Run(const RunArgs& args) {
  // Read every scenario first: a typo in the last file fails before hours of rendering.
  std::vector<bench::Scenario> scenarios;
  for (const std::string& path : args.scenarios) scenarios.push_back(bench::LoadScenario(path, args.overrides));
  if (args.sequences) {
    std::printf("%s", bench::SequencesMarkdown(scenarios).c_str());
    std::printf("\n| scenario | init walls |\n|---|---|\n");
    for (const bench::Scenario& s : scenarios) {
      std::string walls;
      for (const std::string& id : bench::InitWallsOf(s)) walls += (walls.empty() ? "" : ", ") + id;
      std::printf("| %s | %s%s |\n", s.name.c_str(), walls.empty() ? "none" : walls.c_str(),
                  s.init_walls.empty() ? " (around the start, from the plan)" : "");
    }
    return;
  }
  const auto modes_of = [&](const bench::Scenario& s) {
    return args.modes.empty() ? std::vector<std::string>{s.mode} : SplitModes(args.modes);
  };
  // An external peer that is not installed fails the command before anything is rendered; a
  // peer given by its file's path gets its file's name as the mode's folder.
  std::map<std::string, std::string> folder_of;
  for (const bench::Scenario& s : scenarios) {
    for (const std::string& mode : modes_of(s)) {
      const std::optional<bench::ExternalPeer> external = bench::MakeExternalPeer(mode);
      folder_of[mode] = external ? external->mode() : mode;
    }
  }
  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(args.threads);
  std::vector<bench::RunResult> results;
  for (const bench::Scenario& s : scenarios) {
    const std::vector<std::string> modes = modes_of(s);
    const int runs = args.runs > 0 ? args.runs : s.runs;
    for (const std::string& mode : modes) {
      for (int k = args.first_run; k < args.first_run + runs; ++k) {
        const std::string dir =
            (std::filesystem::path(args.out) / s.name / folder_of[mode] / ("run" + std::to_string(k))).string();
        ProgressReport progress(s.name + " " + mode + " run " + std::to_string(k));
        results.push_back(bench::RunScenario(s, mode, k, device, pool, dir, std::ref(progress)));
        const bench::RunResult& r = results.back();
        std::printf("%s %s run %d: %zu frames (%.1f m, %.0f s), tracked %.0f %%, full ATE %s mm\n", s.name.c_str(),
                    mode.c_str(), k, r.frames, r.path_length_m, r.duration_s, 100.0 * r.tracked_fraction,
                    r.ate_rmse_m ? std::to_string(1000.0 * *r.ate_rmse_m).c_str() : "n/a");
      }
    }
  }
  bench::WriteSummary(results, args.out);
  std::printf("\n%s\nwrote %s/summary.md and summary.csv\n", bench::SummaryMarkdown(results).c_str(), args.out.c_str());
}

struct DetectArgs {
  std::vector<std::string> scenarios;
  std::vector<std::string> overrides;
  size_t every = 10;
  std::string out;
  bool sheets = false;
  int threads = 2;
};

void Detect(const DetectArgs& args) {
  std::vector<bench::Scenario> scenarios;
  for (const std::string& path : args.scenarios) scenarios.push_back(bench::LoadScenario(path, args.overrides));
  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(args.threads);
  std::printf(
      "| scenario | segmenter | frames | detections | precision | recall | faces in view | not a wall | wrong plane | "
      "segment ms | detect ms |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const bench::Scenario& s : scenarios) {
    ProgressReport progress(s.name + " detection");
    const bench::DetectionEvaluation e = bench::EvaluateWallDetection(
        s, args.every, device, pool, std::ref(progress),
        args.sheets && !args.out.empty() ? (std::filesystem::path(args.out) / s.name / "sheets").string() : "");
    const bench::WallDetectionResult& r = e.result;
    std::printf("| %s | %s | %zu | %zu | %.1f %% | %.1f %% | %zu | %zu | %zu | %.2f | %.2f |\n", s.name.c_str(),
                slam::ToString(s.slam.walls.segmenter), r.frames, r.detections, 100.0 * r.precision.value_or(0.0),
                100.0 * r.recall.value_or(0.0), r.faces_in_view, r.not_a_wall, r.wrong_plane, e.segment_ms_mean,
                e.detect_ms_mean);
    std::fflush(stdout);
    if (!args.out.empty()) {
      const std::filesystem::path dir = std::filesystem::path(args.out) / s.name;
      std::filesystem::create_directories(dir);
      WriteFileAtomically((dir / "faces.csv").string(), e.faces_csv);
      WriteFileAtomically((dir / "detections.csv").string(), e.detections_csv);
    }
  }
}

}  // namespace

void AddDetectCommand(CLI::App& app) {
  auto args = std::make_shared<DetectArgs>();
  CLI::App* detect = app.add_subcommand(
      "detect",
      "Score the wall detector alone (segmenter and plane fitting, the scenario's slam.walls options) "
      "on every N-th frame of simulated scenarios, with the true up: the segmenter in isolation");
  detect->add_option("scenarios", args->scenarios, "Scenario YAML files (schema: scenarios/README.md)")->required();
  detect->add_option("--every", args->every, "Score every N-th frame (default 10)")->check(CLI::PositiveNumber);
  detect->add_option("--set", args->overrides, "Override a field: key.path=value (repeatable)");
  detect->add_option("--out", args->out,
                     "Folder for per-scenario faces.csv (each face in view: pixels, depth, "
                     "incidence, found) and detections.csv");
  detect->add_flag("--sheets", args->sheets,
                   "With --out: a PNG per scored frame (regions on the colour image, "
                   "beside the labels' wall faces)");
  detect->add_option("--threads", args->threads, "Rendering threads");
  detect->callback([args] { Detect(*args); });
}

void AddRunCommand(CLI::App& app) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* run = app.add_subcommand("run", "Run scenarios through SLAM modes and peers and tabulate the scores");
  run->add_option("scenarios", args->scenarios, "Scenario YAML files (schema: scenarios/README.md)")->required();
  run->add_option("--mode", args->modes,
                  "Comma-separated modes/peers (default: each scenario's slam.mode); external:NAME runs the "
                  "program of peer file NAME (scenarios/peers/NAME.yaml, or a path) on the exported frames");
  run->add_option("--runs", args->runs, "Runs (seeds) per scenario and mode (default: the scenario's)");
  run->add_option("--first-run", args->first_run,
                  "Index of the first run (default 0): run k's sensor-noise seed is the scenario's seed + k, "
                  "the layout and walk stay the scenario's; one run of a series alone, e.g. --first-run 2 --runs 1")
      ->check(CLI::Range(0, 1000));
  run->add_option("--set", args->overrides, "Override a field: key.path=value (repeatable)");
  run->add_option("--out", args->out, "Output folder (default out/run)");
  run->add_option("--threads", args->threads, "Rendering threads");
  run->add_flag("--sequences", args->sequences,
                "Only print what each scenario's walk covers (walls in view, spaces, area, length, "
                "duration), without rendering or running anything");
  run->callback([args] { Run(*args); });
}

void AddOptionsCommand(CLI::App& app) {
  CLI::App* options = app.add_subcommand(
      "options", "Every SLAM option a scenario's slam: (or --set slam.KEY=VALUE) takes, with its type and default");
  options->callback([] { std::printf("%s", bench::SlamOptionsMarkdown().c_str()); });
}

}  // namespace bimslam::cli
