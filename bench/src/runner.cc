#include "bimslam/bench/runner.h"
#include "bimslam/bench/slam_mode.h"
#include "bimslam/bench/wall_eval.h"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include "bimslam/bench/deviations.h"
#include "bimslam/bench/eval.h"
#include "bimslam/bench/external_peer.h"
#include "bimslam/bench/metrics.h"
#include "bimslam/bench/overview.h"
#include "bimslam/bench/peers.h"
#include "bimslam/bench/plots.h"
#include "bimslam/bench/sequence.h"
#include "bimslam/bench/setup.h"
#include "bimslam/bench/point_cloud_io.h"
#include "bimslam/bim/io.h"
#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"
#include "bimslam/sim/dataset_writer.h"

namespace bimslam::bench {
std::vector<std::string> WallsAroundStart(const bim::Model& plan, const Eigen::Vector3d& start_w, double max_dot) {
  // Rays every degree from the start over the plan; each wall's share is the angle over which it
  // is the first wall hit.
  constexpr int kRays = 360;
  const Eigen::Vector2d o = start_w.head<2>();
  std::vector<double> degrees(plan.walls.size(), 0.0);
  for (int k = 0; k < kRays; ++k) {
    const double a = 2.0 * M_PI * k / kRays;
    const Eigen::Vector2d d(std::cos(a), std::sin(a));
    double nearest = std::numeric_limits<double>::infinity();
    int hit = -1;
    for (size_t i = 0; i < plan.walls.size(); ++i) {
      const Eigen::Vector2d p = plan.walls[i].start.head<2>(), e = plan.walls[i].end.head<2>() - p;
      // o + t d = p + s e, t > 0, s in [0, 1].
      const double denominator = d.x() * (-e.y()) - d.y() * (-e.x());
      if (std::abs(denominator) < 1e-12) continue;
      const Eigen::Vector2d q = p - o;
      const double t = (q.x() * (-e.y()) - q.y() * (-e.x())) / denominator;
      const double along = (d.x() * q.y() - d.y() * q.x()) / denominator;
      if (t > 0.0 && along >= 0.0 && along <= 1.0 && t < nearest) {
        nearest = t;
        hit = static_cast<int>(i);
      }
    }
    if (hit >= 0) degrees[hit] += 360.0 / kRays;
  }
  double best = 0.0;
  std::vector<std::string> pair;
  for (size_t i = 0; i < plan.walls.size(); ++i) {
    for (size_t j = i + 1; j < plan.walls.size(); ++j) {
      if (std::abs(plan.walls[i].normal.dot(plan.walls[j].normal)) > max_dot) continue;
      const double score = std::min(degrees[i], degrees[j]);
      if (score > best) {
        best = score;
        pair = {plan.walls[i].id, plan.walls[j].id};
      }
    }
  }
  return pair;
}

namespace {

namespace fs = std::filesystem;

}  // namespace

SequenceStats DescribeScenario(const Scenario& scenario) {
  const SimulatedSetup setup = BuildSimulated(scenario);
  return DescribeSequence(setup.plan, setup.scene.spaces, setup.trajectory, ViewOf(scenario.sensor));
}

std::vector<std::string> InitWallsOf(const Scenario& scenario) {
  if (!scenario.init_walls.empty()) return scenario.init_walls;
  const SimulatedSetup setup = BuildSimulated(scenario);
  return WallsAroundStart(setup.plan, setup.trajectory.PoseAt(setup.trajectory.start_ns()).translation());
}

PeerRun RunPeer(sim::FrameSource& source, Peer& peer, size_t max_frames, const Progress& progress,
                const FrameObserver& observe, bool gravity_from_truth) {
  PeerRun run;
  std::optional<Pose> first_truth, truth_at_first_estimate;
  const auto start = std::chrono::steady_clock::now();
  while (auto f = source.Next()) {
    ++run.frames;
    if (observe) observe(*f);
    if (f->T_w_c) {
      if (!first_truth) {
        first_truth = f->T_w_c;
        // The oracle, asked for by name only: the exact attitude as the up an IMU would give.
        if (gravity_from_truth) peer.SetGravity(f->T_w_c->quaternion().conjugate() * Eigen::Vector3d::UnitZ());
      }
      run.truth.push_back({f->frame.t_ns, *f->T_w_c});
    }
    if (const auto pose = peer.Track(f->frame)) {
      if (run.estimate.empty()) truth_at_first_estimate = f->T_w_c;
      run.estimate.push_back({f->frame.t_ns, *pose});
    }
    if (progress) progress(run.frames, source.size());
    if (max_frames && run.frames >= max_frames) break;
  }
  // A peer's poses are in the frame of its first pose, which may come frames after the first
  // (a SLAM mode waits for its accelerometer, or for a usable image).
  run.anchor = truth_at_first_estimate ? truth_at_first_estimate : first_truth;
  for (StampedPose& p : run.estimate) p.T_w_c = run.anchor.value_or(Pose()) * p.T_w_c;
  peer.Finish(run.anchor.value_or(Pose()), &run.estimate);
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return run;
}

std::optional<AteResult> Score(const PeerRun& run, RunResult* r) {
  r->frames = run.frames;
  r->fps = run.frames / std::max(run.seconds, 1e-9);
  r->tracked_fraction = TrackedFraction(run.estimate.size(), run.frames);
  if (run.estimate.size() < 3 || run.truth.size() < 3) return std::nullopt;
  AteResult ate = ComputeAte(run.truth, run.estimate);
  r->ate_rmse_m = ate.stats.rmse;
  try {
    r->rpe_m_per_m = ComputeRpe(run.truth, run.estimate, 1.0, RpeUnit::kMetres).rmse;
  } catch (const InputError&) {
  }  // walked less than a metre
  return ate;
}

std::vector<MapAte> AtePerMap(const std::vector<slam::FrameReport>& reports, const StampedTrajectory& truth,
                              const StampedTrajectory& estimate) {
  std::map<std::int64_t, Pose> estimate_at;
  for (const StampedPose& p : estimate) estimate_at.emplace(p.t_ns, p.T_w_c);
  std::vector<StampedTrajectory> maps;
  for (const slam::FrameReport& report : reports) {
    if (report.status == slam::TrackStatus::kInitialised || report.status == slam::TrackStatus::kNewMap) {
      maps.emplace_back();
    }
    if (maps.empty() || !slam::IsTracked(report.status)) continue;
    const auto it = estimate_at.find(report.t_ns);
    if (it != estimate_at.end()) maps.back().push_back({report.t_ns, it->second});
  }
  std::vector<MapAte> out;
  for (const StampedTrajectory& m : maps) {
    if (m.size() < 3) continue;
    try {
      const AteResult ate = ComputeAte(truth, m);
      out.push_back({m.front().t_ns * 1e-9, m.back().t_ns * 1e-9, ate.stats.count, ate.stats.rmse});
    } catch (const InputError&) {
    }  // fewer than 3 of its poses have ground truth
  }
  return out;
}

LoopScore ScoreLoops(const slam::LoopReport& report, const StampedTrajectory& truth, double max_error_m,
                     double max_error_deg) {
  LoopScore score;
  score.detected = report.detected;
  score.verified = report.verified;
  score.accepted = report.accepted;
  score.points_fused = report.points_fused;
  score.queries = report.queries;
  score.query_ms_mean = report.query_ms_mean;
  score.pose_graph_ms_mean = report.pose_graph_ms_mean;
  score.correction_ms_mean = report.correction_ms_mean;
  std::map<std::int64_t, const Pose*> truth_at;
  for (const StampedPose& p : truth) truth_at[p.t_ns] = &p.T_w_c;
  const auto judge = [&](const slam::LoopRecord& loop, int* correct, int* wrong) {
    ScoredLoop s;
    s.t_s = loop.t_ns * 1e-9;
    s.loop_t_s = loop.loop_t_ns * 1e-9;
    s.inliers = loop.inliers;
    s.correction_m = loop.correction_m;
    s.correction_deg = loop.correction_deg;
    const auto current = truth_at.find(loop.t_ns), older = truth_at.find(loop.loop_t_ns);
    if (current != truth_at.end() && older != truth_at.end()) {
      const Pose T_true = older->second->Inverse() * *current->second;
      const Pose error = T_true.Inverse() * loop.T_loop_current;
      s.error_m = error.translation().norm();
      s.error_deg = Eigen::AngleAxisd(error.quaternion()).angle() * 180.0 / 3.14159265358979323846;
      s.correct = *s.error_m <= max_error_m && *s.error_deg <= max_error_deg;
      ++*(s.correct ? correct : wrong);
    }
    return s;
  };
  for (const slam::LoopRecord& loop : report.loops)
    score.loops.push_back(judge(loop, &score.correct, &score.false_loops));
  for (const slam::LoopRecord& loop : report.refused) {
    score.refused.push_back(judge(loop, &score.refused_correct, &score.refused_false));
  }
  score.merge_detected = report.merge_detected;
  score.merge_verified = report.merge_verified;
  for (const slam::LoopRecord& merge : report.merges) {
    score.merges.push_back(judge(merge, &score.merges_correct, &score.merges_false));
  }
  for (const slam::LoopRecord& merge : report.refused_merges) {
    score.refused_merges.push_back(judge(merge, &score.refused_merges_correct, &score.refused_merges_false));
  }
  return score;
}

std::optional<double> WithinMapsRmse(const std::vector<MapAte>& maps) {
  double sum = 0.0;
  size_t poses = 0;
  for (const MapAte& m : maps) {
    sum += m.rmse_m * m.rmse_m * static_cast<double>(m.poses);
    poses += m.poses;
  }
  if (poses == 0) return std::nullopt;
  return std::sqrt(sum / static_cast<double>(poses));
}

namespace {

// What only the SLAM modes give: the BIM-frame ATE, the wall matching against the labels'
// ground truth, and the runtime of alignment, matching and optimisation.
void ScoreSlamExtras(const SlamMode& slam_mode, const PeerRun& run, const bim::Model& plan, RunResult* r) {
  const slam::Result& result = *slam_mode.result();
  r->runtime.extract_ms_mean = result.timings.extract_ms_mean;
  r->runtime.track_ms_mean = result.timings.track_ms_mean;
  if (slam_mode.options().walls.enabled) {
    r->runtime.segment_ms_mean = result.timings.segment_ms_mean;
    r->runtime.detect_ms_mean = result.timings.detect_ms_mean;
  }
  if (result.timings.local_ba_calls > 0) {
    r->runtime.local_ba_ms_mean = result.timings.local_ba_ms_mean;
    r->runtime.local_ba_refused = static_cast<size_t>(result.timings.local_ba_refused);
  }
  r->runtime.opt_calls = static_cast<size_t>(result.timings.structure_calls);
  if (result.timings.structure_calls > 0) r->runtime.opt_ms_mean = result.timings.structure_ms_mean;
  if (!result.bim) return;
  const slam::BimReport& bim = *result.bim;
  if (bim.align_calls > 0) r->runtime.align_ms = bim.align_ms_mean;
  if (bim.match_calls > 0) r->runtime.match_ms_mean = bim.match_ms_mean;
  if (bim.relabel_calls > 0) r->runtime.relabel_ms_mean = bim.relabel_ms_mean;
  const StampedTrajectory in_bim = slam_mode.BimFrameTrajectory(/*own_only=*/false);
  if (in_bim.size() >= 3 && run.truth.size() >= 3) {
    try {
      r->ate_bim_frame_rmse_m = ComputeAte(run.truth, in_bim, Alignment::kNone).stats.rmse;
    } catch (const InputError&) {
    }
  }
  std::vector<WallMatchRecord> records;
  for (const slam::MapWall& w : result.walls) {
    if (!slam::IsStable(w, slam_mode.options().bim)) continue;
    WallMatchRecord record;
    record.detected_id = std::to_string(w.id);
    // The ground truth: the face most of its pixels were on (at least half of them; pixels on no
    // face, keys < 0, vote against), as the detection and map-wall scores take it.
    WallLabelVotes votes;
    for (const auto& [key, count] : w.votes) {
      if (key >= 0) {
        votes.Add(static_cast<std::int32_t>(key / 2), key % 2 ? 1 : -1, static_cast<size_t>(count));
      } else {
        votes.Add(-1, 0, static_cast<size_t>(count));
      }
    }
    if (const auto truth = votes.Majority(0.5)) {
      record.truth_wall = truth->first;
      record.truth_face = truth->second;
    }
    if (const auto plane = votes.CoplanarMajority(plan, 0.5)) {
      record.plane_wall = plane->first;
      record.plane_face = plane->second;
    }
    for (const slam::WallMatch& m : bim.matches) {
      if (m.wall != w.id) continue;
      record.predicted_wall = plan.WallIndex(m.bim_wall);
      record.predicted_face = m.side;
    }
    records.push_back(record);
  }
  r->wall_matching = ScoreWallMatching(records, plan);
}

// One line per wall detection: when, the majority face it shows (the wall's id and face; for a
// plane that is no wall, what it is on instead and face 0), how far its plane is from that face,
// the tolerances at its depth, and the outcome.
std::string DetectionsCsv(const WallDetectionResult& d, const bim::Model& plan) {
  std::string csv =
      "t_s,label,face,label_share,depth_m,angle_deg,offset_m,angle_tolerance_deg,offset_tolerance_m,outcome\n";
  char line[256];
  for (const DetectionOutcome& o : d.outcomes) {
    // The wall's id, or for a plane that is no wall what it is on instead.
    const std::string id =
        o.face && o.face->first < plan.walls.size() ? plan.walls[o.face->first].id : o.not_a_wall_label;
    const auto number = [](const std::optional<double>& v, const char* format) {
      char b[32] = "";
      if (v) std::snprintf(b, sizeof b, format, *v);
      return std::string(b);
    };
    std::snprintf(line, sizeof line, "%.6f,%s,%d,%.3f,%.3f,%s,%s,%.3f,%.4f,%s\n", o.t_ns * 1e-9, id.c_str(),
                  o.face ? o.face->second : 0, o.label_share, o.depth_m, number(o.angle_deg, "%.3f").c_str(),
                  number(o.offset_m, "%.4f").c_str(), o.angle_tolerance_deg, o.offset_tolerance_m, ToString(o.kind));
    csv += line;
  }
  return csv;
}

}  // namespace

namespace {

// An external peer's run: the scenario's frames exported into run_dir/dataset (the frames a
// SimulatorSource gives the built-in modes, with the same seed), the program run on them, and
// its trajectory against the export's ground truth, anchored as RunPeer anchors a peer's.
// Without a run folder the run goes into a temporary one, removed after a success (after a
// failure it is kept: the error names its log). The export is removed after a success too
// (its frames are many times the size of everything else); after a failure it stays for
// running the program by hand.
PeerRun RunExternalPeer(const ExternalPeer& peer, const scenes::Scene& scene, const sim::Trajectory& trajectory,
                        const Scenario& s, int run_index, const sim::EmbreeDevice& device, const sim::WorkerPool& pool,
                        const std::string& out_dir, const Progress& progress) {
  const sim::ExportSettings frames_of = ExportSettingsOf(s, run_index);
  std::error_code ec;
  const bool temporary = out_dir.empty();
  const fs::path run_dir =
      temporary ? fs::temp_directory_path() /
                      ("bimslam-" + s.name + "-" + std::to_string(::getpid()) + "-" + std::to_string(frames_of.seed))
                : fs::path(out_dir);
  fs::create_directories(run_dir, ec);
  if (ec) throw InputError(run_dir.string(), "cannot be created: " + ec.message());
  const fs::path dataset = run_dir / "dataset";
  fs::remove_all(dataset, ec);  // a failed run's export: this run writes its own
  sim::ExportDataset(scene, trajectory, frames_of, device, pool, dataset.string(), 0, progress);
  const ExportedFrames frames = ReadExportedFrames(dataset.string());
  PeerRun run;
  run.frames = frames.truth.size();
  run.truth = frames.truth;
  const StampedTrajectory estimate = peer.Run(dataset.string(), run_dir.string(), run.frames, &run.seconds);
  // Its poses are in its own world; as a built-in peer's, they are placed at the truth of the
  // first frame it gives a pose for (scores align them anyway; the figures overlay).
  const auto first = std::find_if(run.truth.begin(), run.truth.end(),
                                  [&](const StampedPose& p) { return p.t_ns == estimate.front().t_ns; });
  run.anchor = first != run.truth.end() ? first->T_w_c : run.truth.front().T_w_c;
  const Pose T_anchor_world = *run.anchor * estimate.front().T_w_c.Inverse();
  for (const StampedPose& p : estimate) run.estimate.push_back({p.t_ns, T_anchor_world * p.T_w_c});
  fs::remove_all(temporary ? run_dir : dataset, ec);
  return run;
}

}  // namespace

RunResult RunScenario(const Scenario& s, const std::string& mode, int run_index, const sim::EmbreeDevice& device,
                      const sim::WorkerPool& pool, const std::string& out_dir, const Progress& progress) {
  // An external peer that is not installed fails the run here, before anything is built.
  const std::optional<ExternalPeer> external = MakeExternalPeer(mode);
  const SimulatedSetup setup = BuildSimulated(s);
  const std::uint64_t seed = RunSeed(s, run_index);
  // The prior handed to the SLAM: the plan with walls omitted and moved (recorded per wall).
  bim::Model prior = bim::Omit(setup.plan, s.prior_omit, s.prior_seed);
  // The two walls the user names for the initial alignment are walls of the prior they hold:
  // omission never takes them (the paper's omission robustness is about the other walls).
  const std::vector<std::string> init_walls =
      s.init_walls.empty()
          ? WallsAroundStart(setup.plan, setup.trajectory.PoseAt(setup.trajectory.start_ns()).translation())
          : s.init_walls;
  if (init_walls.empty() && mode == "bim") {
    throw InputError(s.source, "no two perpendicular walls are in view anywhere along the walk; name two in init_walls",
                     0, "init_walls");
  }
  for (const std::string& id : init_walls) {
    const bim::Wall* w = setup.plan.FindWall(id);
    if (!w || prior.FindWall(id)) continue;
    prior.walls.push_back(*w);
    for (bim::WallPerturbation& p : prior.perturbation) {
      if (p.id == id) p.omitted = false;
    }
  }
  if (s.prior_deviation.max_offset_m > 0.0 || s.prior_deviation.max_angle_rad > 0.0) {
    prior = bim::Deviate(prior, s.prior_deviation.max_offset_m, s.prior_deviation.max_angle_rad,
                         s.prior_seed ^ 0x9e3779b97f4a7c15ull);
  }
  slam::SystemOptions slam_options = s.slam;
  slam_options.bim.init_walls = init_walls;
  std::unique_ptr<Peer> peer;
  const SlamMode* slam_mode = nullptr;
  std::vector<FrameWallTruth> wall_truth;
  PeerRun run;
  if (external) {
    run = RunExternalPeer(*external, setup.scene, setup.trajectory, s, run_index, device, pool, out_dir, progress);
  } else {
    const sim::Renderer renderer(setup.scene, RenderOptionsOf(s), device, pool);
    sim::SimulatorSource source(renderer, setup.trajectory, seed, 0, s.timing);
    peer = MakePeer(mode, source.camera(), slam_options, &prior, &slam_mode);
    FrameObserver observe;
    if (slam_mode && slam_mode->options().walls.enabled) {
      const double max_depth_m = DetectionTolerance::For(s.sensor.depth, slam_mode->options().walls).max_depth_m;
      observe = [&wall_truth, max_depth_m](const sim::SourceFrame& f) {
        if (f.T_w_c) wall_truth.push_back(CountWallFacePixels(f.frame, *f.T_w_c, max_depth_m));
      };
    }
    // The SLAM finds its own up from the frames' IMU and depth: no ground-truth attitude.
    run = RunPeer(source, *peer, 0, progress, observe, /*gravity_from_truth=*/false);
  }
  // A mode that detects walls is scored per frame against what the labels say is in view.
  const bool detects_walls = slam_mode && slam_mode->options().walls.enabled;
  const DetectionTolerance tolerance =
      DetectionTolerance::For(s.sensor.depth, slam_mode ? slam_mode->options().walls : slam_options.walls);
  const std::vector<AsBuiltFace> faces = slam_mode ? AsBuiltWallFaces(setup.scene) : std::vector<AsBuiltFace>{};
  RunResult r;
  r.scenario = s.name;
  r.mode = external ? external->mode() : mode;
  r.seed = seed;
  r.path_length_m = setup.trajectory.PathLength();
  r.duration_s = (setup.trajectory.end_ns() - setup.trajectory.start_ns()) * 1e-9;
  r.sequence = DescribeSequence(setup.plan, setup.scene.spaces, setup.trajectory, ViewOf(s.sensor));
  const std::optional<AteResult> ate = Score(run, &r);
  // A SLAM mode's map in the ground-truth frame: the anchor and alignment of its trajectory.
  std::vector<Eigen::Vector3d> map_w, dense_w;
  if (slam_mode && slam_mode->result()) {
    r.gravity = slam::ToString(slam_mode->result()->gravity);
    if (slam_mode->options().loop.enabled) {
      r.loops = ScoreLoops(slam_mode->result()->loops, run.truth);
      r.loops->maps_at_end = slam_mode->result()->maps_at_end;
    }
    const Pose anchor = run.anchor.value_or(Pose());
    const Pose T_w_estimate = ate ? ate->T_reference_estimate : Pose();
    for (const Eigen::Vector3d& p : slam_mode->MapPoints(anchor)) map_w.push_back(T_w_estimate * p);
    dense_w = slam_mode->DenseCloud(anchor);
    for (Eigen::Vector3d& p : dense_w) p = T_w_estimate * p;
    // Points farther than 0.5 m from any wall face are clutter, furniture or the floor (the
    // walls are what the BIM can judge); they are counted out of the RMSE, and the inlier
    // fraction in metrics.json says how many that was. The dense cloud is scored the same way.
    MapErrorOptions map_options;
    map_options.max_distance_m = 0.5;
    const ReferenceCloud bim_cloud(SampleBimWalls(setup.scene.plan)), as_built_cloud(SampleAsBuiltWalls(setup.scene));
    r.map_error_bim = ComputeMapError(map_w, bim_cloud, Pose(), map_options);
    r.map_error_as_built = ComputeMapError(map_w, as_built_cloud, Pose(), map_options);
    r.dense_error_bim = ComputeMapError(dense_w, bim_cloud, Pose(), map_options);
    r.dense_error_as_built = ComputeMapError(dense_w, as_built_cloud, Pose(), map_options);
    r.dense_keyframes = slam_mode->DenseKeyframes();
    r.ate_per_map = AtePerMap(slam_mode->reports(), run.truth, run.estimate);
    r.ate_within_maps_rmse_m = WithinMapsRmse(r.ate_per_map);
    if (detects_walls) {
      std::map<std::int64_t, const slam::FrameReport*> report_at;
      for (const slam::FrameReport& report : slam_mode->reports()) report_at[report.t_ns] = &report;
      WallDetectionScorer scorer(faces, tolerance);
      for (const FrameWallTruth& truth : wall_truth) {
        const auto it = report_at.find(truth.t_ns);
        const bool reported = it != report_at.end();
        scorer.AddFrame(truth, reported ? it->second->detected_planes : std::vector<slam::DetectedPlane>{});
      }
      r.wall_detection = scorer.result();
      r.detection_tolerance = tolerance;
      if (const std::optional<Pose> T_estimate_slam = slam_mode->EstimateFromSlamWorld(anchor)) {
        r.map_wall_planes = ScoreMapWallPlanes(slam_mode->result()->walls, T_w_estimate * *T_estimate_slam, faces,
                                               slam_mode->options().bim, tolerance.min_label_share);
      }
    }
    ScoreSlamExtras(*slam_mode, run, setup.plan, &r);
  }
  if (!out_dir.empty()) {
    fs::create_directories(out_dir);
    WriteFileAtomically((fs::path(out_dir) / "metrics.json").string(), MetricsJson(r, &setup.plan));
    WriteTumTrajectory((fs::path(out_dir) / "trajectory.tum").string(), run.estimate);
    WriteTumTrajectory((fs::path(out_dir) / "groundtruth.tum").string(), run.truth);
    bim::SaveJson((fs::path(out_dir) / "bim_prior.json").string(), prior);
    // The bim mode's as-built vs as-planned report, judged along its own trajectory in the BIM frame.
    std::vector<bim::PlanMark> marks;
    // Only the maps whose own alignment was confirmed are judged; the whole trajectory is written
    // in the BIM frame, maps without one placed by the nearest that has one.
    const StampedTrajectory confirmed =
        slam_mode ? slam_mode->BimFrameTrajectory(/*own_only=*/true) : StampedTrajectory{};
    if (!confirmed.empty()) {
      const std::vector<WallDeviation> deviations =
          Deviations(*slam_mode->result(), prior, confirmed, ViewOf(s.sensor), 2.0, slam_mode->options().bim);
      WriteFileAtomically((fs::path(out_dir) / "deviations.json").string(), DeviationsJson(deviations));
      marks = DeviationMarks(deviations, prior, *slam_mode->result());
      WriteTumTrajectory((fs::path(out_dir) / "trajectory_bim.tum").string(),
                         slam_mode->BimFrameTrajectory(/*own_only=*/false));
    }
    WritePlanOverlay(setup.plan, run.truth, run.estimate, ate ? ate->T_reference_estimate : Pose(),
                     (fs::path(out_dir) / "plan_overlay.png").string(), marks);
    if (ate) WriteAteOverTime(*ate, s.name + " " + mode, (fs::path(out_dir) / "ate_over_time.png").string());
    OverviewContent overview{&setup.scene, &setup.plan, map_w, {}, {}, s.name + " " + mode};
    overview.paths = {
        TrajectoryPath(run.truth, Pose(), {0, 160, 0}, "ground truth"),
        TrajectoryPath(run.estimate, ate ? ate->T_reference_estimate : Pose(), {220, 30, 30}, "estimate (aligned)")};
    WriteOverview(overview, (fs::path(out_dir) / "overview.png").string());
    if (slam_mode && slam_mode->result()->bim) {
      WriteFileAtomically((fs::path(out_dir) / "bim_matches.json").string(),
                          BimMatchesJson(*slam_mode->result(), prior, slam_options.bim.init_walls));
    }
    if (slam_mode) {
      WriteFileAtomically((fs::path(out_dir) / "frames.csv").string(), slam_mode->ReportsCsv());
      WritePointCloudPly((fs::path(out_dir) / "map.ply").string(), map_w);
      WritePointCloudPly((fs::path(out_dir) / "dense.ply").string(), dense_w);
    }
    if (r.wall_detection) {
      WriteFileAtomically((fs::path(out_dir) / "detections.csv").string(),
                          DetectionsCsv(*r.wall_detection, setup.plan));
    }
  }
  return r;
}

namespace {

// Left: the colour image, each segmented region tinted by its index (walls), floor grey;
// right: the labels' wall faces, each its own colour (white: a wall's end, top or reveal).
void WriteDetectionSheet(const RgbdFrame& frame, const slam::Segmentation& segmentation, const std::string& dir,
                         std::int64_t t_ns) {
  const int w = frame.colour.width(), h = frame.colour.height();
  cv::Mat sheet(h, 2 * w, CV_8UC3, cv::Scalar(0, 0, 0));
  const auto tint = [](std::uint64_t key) {
    const std::uint64_t x = key * 0x9e3779b97f4a7c15ull;
    return cv::Vec3b(static_cast<uchar>(64 + (x >> 8) % 192), static_cast<uchar>(64 + (x >> 24) % 192),
                     static_cast<uchar>(64 + (x >> 40) % 192));
  };
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const Rgb8 c = frame.colour(u, v);
      cv::Vec3b px(c.b, c.g, c.r);
      const int r = segmentation.region(u, v);
      if (r >= 0) {
        const cv::Vec3b t = segmentation.kinds[r] == slam::RegionKind::kFloor ? cv::Vec3b(128, 128, 128) : tint(r + 1);
        for (int i = 0; i < 3; ++i) px[i] = static_cast<uchar>((px[i] + 3 * t[i]) / 4);
      } else {
        for (int i = 0; i < 3; ++i) px[i] = static_cast<uchar>(px[i] / 4);  // in no region: dark
      }
      sheet.at<cv::Vec3b>(v, u) = px;
      if (frame.labels && frame.labels->wall_face(u, v) != 0) {
        sheet.at<cv::Vec3b>(v, w + u) =
            tint(static_cast<std::uint64_t>(frame.labels->wall_index(u, v)) * 2 + (frame.labels->wall_face(u, v) > 0));
      } else if (frame.labels && frame.labels->semantic(u, v) == SemanticClass::kWall) {
        sheet.at<cv::Vec3b>(v, w + u) = cv::Vec3b(255, 255, 255);  // a wall's end, top or reveal
      }
    }
  }
  char name[64];
  std::snprintf(name, sizeof name, "/%09.3f.png", t_ns * 1e-9);
  std::filesystem::create_directories(dir);
  cv::imwrite(dir + name, sheet);
}

// Every `every`-th frame of a scenario's walk, rendered with the noise the run's source gives
// that frame index: f(frame, T_w_colour), then progress(done, total).
void ForEveryNthFrame(const Scenario& s, const SimulatedSetup& setup, const sim::Renderer& renderer, size_t every,
                      const Progress& progress, const std::function<void(RgbdFrame&, const Pose&)>& f) {
  const double rate = s.sensor.depth.rate_hz;
  const auto frames = static_cast<size_t>((setup.trajectory.end_ns() - setup.trajectory.start_ns()) * 1e-9 * rate) + 1;
  const size_t step = std::max<size_t>(every, 1);
  sim::RenderedFrame rendered;
  for (size_t k = 0; k < frames; k += step) {
    const std::int64_t t = setup.trajectory.start_ns() + static_cast<std::int64_t>(std::llround(k * 1e9 / rate));
    renderer.Render([&](std::int64_t at) { return setup.trajectory.PoseAt(at); }, t, sim::FrameNoiseSeed(s.seed, k),
                    rendered);
    RgbdFrame frame = rendered.ToRgbdFrame();
    frame.t_ns = t;
    f(frame, rendered.T_w_colour);
    if (progress) progress(k / step + 1, (frames + step - 1) / step);
  }
}

}  // namespace

DetectionEvaluation EvaluateWallDetection(const Scenario& s, size_t every, const sim::EmbreeDevice& device,
                                          const sim::WorkerPool& pool, const Progress& progress,
                                          const std::string& sheet_dir) {
  using Clock = std::chrono::steady_clock;
  const SimulatedSetup setup = BuildSimulated(s);
  const sim::Renderer renderer(setup.scene, RenderOptionsOf(s), device, pool);
  const CameraModel camera = renderer.colour_camera();
  const slam::WallsOptions& walls = s.slam.walls;
  const std::unique_ptr<slam::Segmenter> segmenter = slam::MakeSegmenter(walls);
  const slam::PlaneDetector detector(camera, walls.detector);
  DetectionEvaluation out;
  out.tolerance = DetectionTolerance::For(s.sensor.depth, walls);
  const std::vector<AsBuiltFace> faces = AsBuiltWallFaces(setup.scene);
  WallDetectionScorer scorer(faces, out.tolerance);
  std::map<WallFace, Plane> face_planes;
  for (const AsBuiltFace& f : faces) face_planes.emplace(f.face, f.plane_w);
  out.faces_csv = "t_s,wall,face,pixels,depth_m,incidence_deg,found\n";
  double segment_ms = 0.0, detect_ms = 0.0;
  size_t evaluated = 0;
  ForEveryNthFrame(s, setup, renderer, every, progress, [&](RgbdFrame& frame, const Pose& T_w_c) {
    const std::int64_t t = frame.t_ns;
    const Eigen::Vector3d up_c = T_w_c.quaternion().conjugate() * Eigen::Vector3d::UnitZ();
    const auto s0 = Clock::now();
    const slam::Segmentation segmentation = segmenter->Segment(frame, camera, up_c);
    const auto s1 = Clock::now();
    Rng rng(walls.seed ^ (0x9e3779b97f4a7c15ull * static_cast<std::uint64_t>(frame.t_ns)));
    const std::vector<slam::PlaneObservation> planes = detector.Detect(frame, segmentation, up_c, rng);
    const auto s2 = Clock::now();
    segment_ms += std::chrono::duration<double, std::milli>(s1 - s0).count();
    detect_ms += std::chrono::duration<double, std::milli>(s2 - s1).count();
    ++evaluated;
    std::vector<slam::DetectedPlane> detections;
    for (const slam::PlaneObservation& o : planes) detections.push_back(slam::ReportedPlane(o));
    const FrameWallTruth truth = CountWallFacePixels(frame, T_w_c, out.tolerance.max_depth_m);
    const size_t found_before = scorer.result().outcomes.size();
    scorer.AddFrame(truth, detections);
    // Which faces this frame's true positives found, for the per-face lines.
    std::vector<WallFace> found;
    for (size_t i = found_before; i < scorer.result().outcomes.size(); ++i) {
      const DetectionOutcome& o = scorer.result().outcomes[i];
      if (o.kind == DetectionOutcomeKind::kTruePositive && o.face) found.push_back(*o.face);
    }
    // Per face in view: its pixels' mean depth and the angle between its normal and the ray to
    // their centroid.
    std::map<WallFace, std::pair<Eigen::Vector3d, double>> sums;
    const PixelLabels& labels = *frame.labels;
    for (int v = 0; v < frame.depth.height(); ++v) {
      for (int u = 0; u < frame.depth.width(); ++u) {
        const float z = frame.depth(u, v);
        if (labels.semantic(u, v) != SemanticClass::kWall || labels.wall_index(u, v) < 0 ||
            labels.wall_face(u, v) == 0 || !(std::isfinite(z) && z > 0.f && z <= out.tolerance.max_depth_m)) {
          continue;
        }
        const WallFace face{static_cast<size_t>(labels.wall_index(u, v)), labels.wall_face(u, v) > 0 ? +1 : -1};
        auto& [p, n] = sums.try_emplace(face, Eigen::Vector3d::Zero(), 0.0).first->second;
        p += camera.Unproject(Eigen::Vector2d(u, v), z);
        n += 1.0;
      }
    }
    const Pose T_c_w = T_w_c.Inverse();
    for (const auto& [face, pixels] : truth.face_pixels) {
      if (pixels < out.tolerance.min_face_pixels) continue;
      const auto& [p_sum, n] = sums[face];
      const Eigen::Vector3d centroid = p_sum / std::max(n, 1.0);
      const auto plane = face_planes.find(face);
      double incidence = 0.0;
      if (plane != face_planes.end()) {
        const Eigen::Vector3d normal_c = plane->second.Transformed(T_c_w).normal();
        incidence = std::acos(std::min(1.0, std::abs(normal_c.dot(centroid.normalized())))) * 180.0 / M_PI;
      }
      char line[160];
      std::snprintf(line, sizeof line, "%.6f,%s,%d,%zu,%.3f,%.1f,%d\n", t * 1e-9,
                    face.first < setup.plan.walls.size() ? setup.plan.walls[face.first].id.c_str() : "?", face.second,
                    pixels, centroid.z(), incidence,
                    std::find(found.begin(), found.end(), face) != found.end() ? 1 : 0);
      out.faces_csv += line;
    }
    if (!sheet_dir.empty()) WriteDetectionSheet(frame, segmentation, sheet_dir, t);
  });
  out.result = scorer.result();
  out.detections_csv = DetectionsCsv(out.result, setup.plan);
  if (evaluated) {
    out.segment_ms_mean = segment_ms / evaluated;
    out.detect_ms_mean = detect_ms / evaluated;
  }
  return out;
}

WalkStats MeasureScenarioWalk(const Scenario& s, size_t every, const sim::EmbreeDevice& device,
                              const sim::WorkerPool& pool, const WalkStatsOptions& options, const Progress& progress) {
  const SimulatedSetup setup = BuildSimulated(s);
  const sim::Renderer renderer(setup.scene, RenderOptionsOf(s), device, pool);
  const ViewMeter meter(renderer.colour_camera(), options, s.slam.extractor);
  WalkStatsCollector collector(std::filesystem::path(s.source).stem().string(), options);
  StampedTrajectory poses;
  constexpr std::int64_t kMotionCaptureStep = 10'000'000;  // 100 Hz
  for (std::int64_t t = setup.trajectory.start_ns(); t <= setup.trajectory.end_ns(); t += kMotionCaptureStep) {
    poses.push_back({t, setup.trajectory.PoseAt(t)});
  }
  collector.SetPoses(std::move(poses));
  ForEveryNthFrame(s, setup, renderer, every, progress, [&](RgbdFrame& frame, const Pose& T_w_c) {
    ViewStats view = meter.Measure(frame, T_w_c.quaternion().conjugate() * Eigen::Vector3d::UnitZ());
    view.t_ns = frame.t_ns;
    collector.AddView(view);
  });
  return collector.Finish();
}

}  // namespace bimslam::bench
