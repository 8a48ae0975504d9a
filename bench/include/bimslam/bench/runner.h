// The scenario runner: scenario -> scene -> simulated frames (streamed, nothing written unless
// asked) -> a SLAM mode or peer -> scoring; and the summary tables over many runs.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "bimslam/bench/eval.h"
#include "bimslam/bench/map_eval.h"
#include "bimslam/bench/metrics.h"
#include "bimslam/bench/peers.h"
#include "bimslam/bench/scenario.h"
#include "bimslam/bench/wall_eval.h"
#include "bimslam/sim/frame_source.h"
#include "bimslam/sim/renderer.h"

namespace bimslam::bench {

struct RunResult {
  std::string scenario, mode;
  std::uint64_t seed = 0;
  size_t frames = 0;
  double tracked_fraction = 0.0;
  std::optional<double> ate_rmse_m, rpe_m_per_m;
  double path_length_m = 0.0, duration_s = 0.0;
  double fps = 0.0;
  // What only the SLAM modes produce (null in metrics.json for the odometry peers): the ATE of
  // the trajectory as the run placed it in the BIM frame, the map against the as-planned BIM
  // (the paper's map RMSE) and the as-built walls, wall matching, and the SLAM's timers.
  std::optional<double> ate_bim_frame_rmse_m;
  std::optional<MapError> map_error_bim, map_error_as_built;
  std::optional<WallMatchingResult> wall_matching;
  RuntimeStats runtime;
  bool failed() const { return tracked_fraction < 0.5; }  // the paper's dashes
};

// progress(frames done, frames in all) is called after every frame.
using Progress = std::function<void(size_t, size_t)>;

// A source's frames through a peer: the estimate (anchored at the first ground-truth pose, when
// the source has one, so that the trajectories overlay) and the ground truth where there is one.
struct PeerRun {
  StampedTrajectory estimate, truth;
  size_t frames = 0;
  double seconds = 0.0;  // wall time
};
PeerRun RunPeer(sim::FrameSource& source, Peer& peer, size_t max_frames = 0, const Progress& progress = {});

// Frames, frames/s, tracked fraction, ATE and RPE of a peer run into `result`; returns the ATE
// (for the figures) when at least three poses have ground truth.
std::optional<AteResult> Score(const PeerRun& run, RunResult* result);

// One run (run_index selects the seed: scenario seed + index). With out_dir, writes there
// metrics.json (MetricsJson), trajectory.tum, groundtruth.tum, bim_prior.json, plan_overlay.png,
// ate_over_time.png and overview.png (and map.ply when the mode makes a map).
RunResult RunScenario(const Scenario& scenario, const std::string& mode, int run_index,
                      const sim::EmbreeDevice& device, const sim::WorkerPool& pool,
                      const std::string& out_dir, const Progress& progress = {});

// summary.md and summary.csv: one row per scenario, one column per mode, means over runs, the
// best ATE per row in bold, failed runs (tracked < 50 %) as a dash.
void WriteSummary(const std::vector<RunResult>& results, const std::string& out_dir);
std::string SummaryMarkdown(const std::vector<RunResult>& results);

}  // namespace bimslam::bench
