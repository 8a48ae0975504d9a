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
#include "bimslam/bench/plane_eval.h"
#include "bimslam/bench/scenario.h"
#include "bimslam/bench/sequence.h"
#include "bimslam/bench/walk_stats.h"
#include "bimslam/bench/wall_eval.h"
#include "bimslam/sim/frame_source.h"
#include "bimslam/sim/renderer.h"

namespace bimslam::bench {

// The ATE of one of a SLAM run's maps on its own (SE(3)-aligned by itself).
struct MapAte {
  double start_s = 0.0, end_s = 0.0;  // its first and last tracked frame
  size_t poses = 0;
  double rmse_m = 0.0;
};

// A loop the SLAM accepted, judged against the ground truth: the error of its measured
// relative pose (T_loop_current) against the true one at the two keyframes' times.
struct ScoredLoop {
  double t_s = 0.0, loop_t_s = 0.0;  // the current and the older keyframe's times
  int inliers = 0;
  double correction_m = 0.0, correction_deg = 0.0;  // how far it moved the current keyframe
  std::optional<double> error_m, error_deg;         // nullopt: no truth at one of the times
  bool correct = false;                             // within the bounds (see ScoreLoops)
};

// The loop closure's counts and timings (slam::LoopReport) and its loops judged.
struct LoopScore {
  int detected = 0, verified = 0, accepted = 0, points_fused = 0, queries = 0;
  double query_ms_mean = 0.0, pose_graph_ms_mean = 0.0, correction_ms_mean = 0.0;
  int correct = 0, false_loops = 0;  // of the accepted ones judged (no truth: neither)
  std::vector<ScoredLoop> loops;
  // The verified loops the drift bound refused, judged alike: a false one refused is a
  // look-alike kept out, a correct one a loop lost.
  int refused_correct = 0, refused_false = 0;
  std::vector<ScoredLoop> refused;
  // Merges of an older map into the current one (slam::LoopReport), judged as loops are.
  int merge_detected = 0, merge_verified = 0;
  int merges_correct = 0, merges_false = 0;
  std::vector<ScoredLoop> merges;
  int refused_merges_correct = 0, refused_merges_false = 0;
  std::vector<ScoredLoop> refused_merges;
  int maps_at_end = 0;  // slam::Result::maps_at_end
  // Correct over judged, of the accepted loops and merges; nullopt without any judged.
  std::optional<double> Precision() const {
    const int good = correct + merges_correct, judged = good + false_loops + merges_false;
    return judged > 0 ? std::optional<double>(static_cast<double>(good) / judged) : std::nullopt;
  }
};

// An accepted loop is false when its relative pose is more than max_error_m or max_error_deg
// from the truth's (issue 23: 0.3 m, 5 degrees).
LoopScore ScoreLoops(const slam::LoopReport& report, const StampedTrajectory& truth, double max_error_m = 0.3,
                     double max_error_deg = 5.0);

struct RunResult {
  std::string scenario, mode;
  std::uint64_t seed = 0;
  size_t frames = 0;
  double tracked_fraction = 0.0;
  std::optional<double> ate_rmse_m, rpe_m_per_m;
  double path_length_m = 0.0, duration_s = 0.0;
  // Simulated runs: what the walk covers, in the paper's sequence-table columns.
  std::optional<SequenceStats> sequence;
  double fps = 0.0;
  // What only the SLAM modes produce (null in metrics.json for the odometry peers): the ATE of
  // the trajectory as the run placed it in the BIM frame, the map against the as-planned BIM
  // (the paper's map RMSE) and the as-built walls, wall matching, and the SLAM's timers.
  std::optional<double> ate_bim_frame_rmse_m;
  // A SLAM run starts a new map where the camera was last known when it stays lost: the ATE of
  // each map by itself, and their pose-weighted RMS, say how well it tracked within its maps,
  // apart from how the maps came to lie against each other (which the whole-run ATE adds).
  std::vector<MapAte> ate_per_map;
  std::optional<double> ate_within_maps_rmse_m;
  std::optional<MapError> map_error_bim, map_error_as_built;
  // The dense cloud of keyframe depth at the final poses (DenseCloudOptions), scored the same
  // way as the map points, and how many keyframes it came from.
  std::optional<MapError> dense_error_bim, dense_error_as_built;
  std::optional<size_t> dense_keyframes;
  // SLAM modes: where the map's up came from (slam::Result::gravity).
  std::optional<std::string> gravity;
  // SLAM modes with loop closure on: its counts, timings and loops judged.
  std::optional<LoopScore> loops;
  // The walls and bim modes on labelled frames: per-frame wall detection against the labels
  // and the map walls' planes against the as-built faces (plane_eval.h).
  std::optional<WallDetectionResult> wall_detection;
  std::optional<DetectionTolerance> detection_tolerance;
  std::optional<MapWallPlaneErrors> map_wall_planes;
  std::optional<WallMatchingResult> wall_matching;
  RuntimeStats runtime;
  bool failed() const { return tracked_fraction < 0.5; }  // the paper's dashes
};

// progress(frames done, frames in all) is called after every frame.
using Progress = std::function<void(size_t, size_t)>;
// observe(frame) is called with every frame before the peer tracks it: what scoring needs of
// the frames themselves (their labels) is taken there, since frames are streamed, not kept.
using FrameObserver = std::function<void(const sim::SourceFrame&)>;

// A source's frames through a peer: the estimate (anchored at the ground-truth pose of the
// frame of its first pose, when the source has one, so that the trajectories overlay) and the
// ground truth where there is one.
struct PeerRun {
  StampedTrajectory estimate, truth;
  // The anchor: the truth at the first estimated frame (the first truth when that frame has none).
  std::optional<Pose> anchor;
  size_t frames = 0;
  double seconds = 0.0;  // wall time
};
// gravity_from_truth: an oracle for replays only (`replay --gravity-from-truth`, z-up ground
// truth such as TUM's): the first ground-truth attitude is the peer's up. Otherwise, as on a
// real device, a SLAM mode finds up itself (SystemOptions::gravity: accelerometer, level surfaces).
PeerRun RunPeer(sim::FrameSource& source, Peer& peer, size_t max_frames = 0, const Progress& progress = {},
                const FrameObserver& observe = {}, bool gravity_from_truth = false);

// Frames, frames/s, tracked fraction, ATE and RPE of a peer run into `result`; returns the ATE
// (for the figures) when at least three poses have ground truth.
std::optional<AteResult> Score(const PeerRun& run, RunResult* result);

// The ATE of each map of a SLAM run: its maps begin at the frames reported kInitialised or
// kNewMap, and hold the tracked frames up to the next; maps with fewer than 3 poses that match
// the truth are left out.
std::vector<MapAte> AtePerMap(const std::vector<slam::FrameReport>& reports, const StampedTrajectory& truth,
                              const StampedTrajectory& estimate);
// Their pose-weighted RMS; nullopt without maps.
std::optional<double> WithinMapsRmse(const std::vector<MapAte>& maps);

// The two perpendicular walls (normals within acos(max_dot) of a right angle) of the space a walk
// starts in, as a person on site names them from the plan and where they stand: of the walls
// seen first along rays from the start in every direction, the pair whose smaller one fills the
// widest angle (ties: the plan's order). Empty when no perpendicular pair surrounds the start.
std::vector<std::string> WallsAroundStart(const bim::Model& plan, const Eigen::Vector3d& start_w, double max_dot = 0.1);

// The scenario's init_walls, or when it names none, the two around the walk's start.
std::vector<std::string> InitWallsOf(const Scenario& scenario);

// What a scenario's walk covers (its building, stage and walk built, nothing rendered).
SequenceStats DescribeScenario(const Scenario& scenario);

// One run (run_index selects the seed: scenario seed + index). With out_dir, writes there
// metrics.json (MetricsJson), trajectory.tum, groundtruth.tum, bim_prior.json, plan_overlay.png,
// ate_over_time.png and overview.png (and map.ply, dense.ply and frames.csv when the mode makes
// a map, detections.csv when it detects walls). An external peer's mode ("external:NAME",
// external_peer.h) runs its program on an export of the same frames in out_dir (a temporary
// folder without one), with peer.log and the program's work/ folder beside the outputs.
RunResult RunScenario(const Scenario& scenario, const std::string& mode, int run_index, const sim::EmbreeDevice& device,
                      const sim::WorkerPool& pool, const std::string& out_dir, const Progress& progress = {});

}  // namespace bimslam::bench

namespace bimslam::bench {

// The wall detector alone (segmenter and plane detector, the scenario's slam.walls options) on
// every `every`-th frame of a simulated scenario, scored against the labels as the walls mode's
// detections are (plane_eval.h). Up is the frame's true up here: this measures the segmenter in
// isolation, for tuning and diagnosis; the runs of the SLAM modes score it with their own up.
struct DetectionEvaluation {
  WallDetectionResult result;
  DetectionTolerance tolerance;
  // One line per face in view: t_s,wall,face,pixels,depth_m,incidence_deg,found.
  std::string faces_csv;
  std::string detections_csv;  // as detections.csv of a run
  double segment_ms_mean = 0.0, detect_ms_mean = 0.0;
};
// sheet_dir: when not empty, a PNG per evaluated frame there (colour with the detected walls'
// inliers tinted, beside the labels' wall faces), for looking at what was missed and why.
DetectionEvaluation EvaluateWallDetection(const Scenario& scenario, size_t every, const sim::EmbreeDevice& device,
                                          const sim::WorkerPool& pool, const Progress& progress = {},
                                          const std::string& sheet_dir = "");

}  // namespace bimslam::bench

namespace bimslam::bench {

// A simulated scenario's walk and view figures (walk_stats.h), measured as a recording's are:
// motion from the camera's poses every 10 ms (as motion capture samples them), view and texture
// on every `every`-th rendered frame, with the frames' noise as the run's source renders them.
WalkStats MeasureScenarioWalk(const Scenario& scenario, size_t every, const sim::EmbreeDevice& device,
                              const sim::WorkerPool& pool, const WalkStatsOptions& options = {},
                              const Progress& progress = {});

}  // namespace bimslam::bench
