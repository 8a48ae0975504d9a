#include "bimslam/bench/runner.h"
#include "bimslam/bench/slam_mode.h"
#include "bimslam/bench/wall_eval.h"

#include <nlohmann/json.hpp>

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
#include "bimslam/bench/metrics.h"
#include "bimslam/bench/overview.h"
#include "bimslam/bench/peers.h"
#include "bimslam/bench/plots.h"
#include "bimslam/bench/point_cloud_io.h"
#include "bimslam/bim/io.h"
#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"
#include "bimslam/sim/sim_scenario.h"

namespace bimslam::bench {
namespace {

namespace fs = std::filesystem;

struct Setup {
  bim::Model plan;
  scenes::Scene scene;
  sim::Trajectory trajectory;
};

Setup Build(const Scenario& s) {
  sim::Building building = sim::LoadBuilding(s.preset, s.bim, s.storey, s.seed, s.source);
  for (const std::string& id : s.init_walls) {
    if (!building.plan.FindWall(id)) throw InputError(s.source, "no wall '" + id + "' in the plan", 0, "init_walls");
  }
  scenes::SceneOptions options = s.as_built;
  options.seed = s.seed;
  options.stage = s.stage.value_or(building.stage);
  scenes::Scene scene = scenes::BuildScene(building.plan, building.spaces, options);
  sim::Trajectory trajectory = sim::WalkScene(scene, s.waypoints, s.walk, s.path_length_m, s.duration_s);
  return {std::move(building.plan), std::move(scene), std::move(trajectory)};
}

std::string Millimetres(const std::optional<double>& m) {
  if (!m) return "n/a";
  char b[32];
  std::snprintf(b, sizeof(b), "%.1f", 1000.0 * *m);
  return b;
}

}  // namespace

PeerRun RunPeer(sim::FrameSource& source, Peer& peer, size_t max_frames, const Progress& progress) {
  PeerRun run;
  std::optional<Pose> first_truth;
  const auto start = std::chrono::steady_clock::now();
  while (auto f = source.Next()) {
    ++run.frames;
    if (f->T_w_c) {
      if (!first_truth) {
        first_truth = f->T_w_c;
        // The simulator's exact attitude stands in for the gravity an IMU measures at rest.
        peer.SetGravity(f->T_w_c->quaternion().conjugate() * Eigen::Vector3d::UnitZ());
      }
      run.truth.push_back({f->frame.t_ns, *f->T_w_c});
    }
    if (const auto pose = peer.Track(f->frame)) {
      run.estimate.push_back({f->frame.t_ns, first_truth ? *first_truth * *pose : *pose});
    }
    if (progress) progress(run.frames, source.size());
    if (max_frames && run.frames >= max_frames) break;
  }
  peer.Finish(first_truth.value_or(Pose()), &run.estimate);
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

namespace {

// Two perpendicular walls the walk will see early and well, as a user picks them on the plan
// picture when the scenario names none: they know where they start and which way they go first.
// Over the first third of the walk (at most 30 s), every 0.5 s, the seconds each wall face is in
// view (at least a metre of it in the camera's horizontal field, 0.3 m to the range where the
// depth starts to drop out, no other wall in between); the pair of perpendicular faces whose
// less-seen face is in view longest wins (ties: the order of the plan).
std::vector<std::string> WallsSeenEarly(const bim::Model& plan, const sim::Trajectory& trajectory,
                                       const sim::SensorProfile& sensor) {
  ViewModel view;
  view.half_fov_rad = std::atan2(0.5 * sensor.colour.width, sensor.colour.fx);
  view.max_range_m = sensor.depth.dropout_start_m;
  const std::int64_t span = std::min<std::int64_t>((trajectory.end_ns() - trajectory.start_ns()) / 3, 30'000'000'000);
  StampedTrajectory poses;
  for (std::int64_t t = trajectory.start_ns(); t <= trajectory.start_ns() + span; t += 500'000'000) {
    poses.push_back({t, trajectory.PoseAt(t)});
  }
  const std::vector<double> seen = FaceViewSeconds(plan, poses, view);
  double best = 0.0;
  std::vector<std::string> pair;
  for (size_t i = 0; i < plan.walls.size(); ++i) {
    for (size_t j = i + 1; j < plan.walls.size(); ++j) {
      if (std::abs(plan.walls[i].normal.dot(plan.walls[j].normal)) > 0.1) continue;  // not perpendicular
      for (int fi = 0; fi < 2; ++fi) {
        for (int fj = 0; fj < 2; ++fj) {
          const double score = std::min(seen[2 * i + fi], seen[2 * j + fj]);
          if (score > best) {
            best = score;
            pair = {plan.walls[i].id, plan.walls[j].id};
          }
        }
      }
    }
  }
  return pair;
}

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
  if (result.timings.local_ba_calls > 0) r->runtime.local_ba_ms_mean = result.timings.local_ba_ms_mean;
  r->runtime.opt_calls = static_cast<size_t>(result.timings.structure_calls);
  if (result.timings.structure_calls > 0) r->runtime.opt_ms_mean = result.timings.structure_ms_mean;
  if (!result.bim) return;
  const slam::BimReport& bim = *result.bim;
  if (bim.align_calls > 0) r->runtime.align_ms = bim.align_ms_mean;
  if (bim.match_calls > 0) r->runtime.match_ms_mean = bim.match_ms_mean;
  const StampedTrajectory in_bim = slam_mode.BimFrameTrajectory();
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
    std::int64_t best_key = -1;
    int best_votes = 0;
    for (const auto& [key, votes] : w.votes) {
      if (votes > best_votes) {
        best_votes = votes;
        best_key = key;
      }
    }
    if (best_key >= 0) {
      record.truth_wall = static_cast<size_t>(best_key / 2);
      record.truth_face = best_key % 2 ? 1 : -1;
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

// The alignment, every match with its score, and per matched BIM wall the as-built deviation
// from the plan (offset along the face normal at the seen wall's centre, and angle).
std::string BimMatchesJson(const slam::Result& result, const bim::Model& prior, const std::vector<std::string>& init) {
  const slam::BimReport& b = *result.bim;
  nlohmann::json j;
  j["init_walls"] = init;
  j["aligned"] = b.aligned;
  j["alignment"] = {{"accepted", b.alignment.accepted},
                    {"residual_m", b.alignment.residual},
                    {"reason", b.alignment.reason},
                    {"rejected_before", b.rejected_alignments},
                    {"rejections", b.rejections}};
  if (b.aligned) {
    const Pose& T = b.alignment.T_map_bim;
    j["alignment"]["T_map_bim"] = {{"t", {T.translation().x(), T.translation().y(), T.translation().z()}},
                                   {"q_xyzw", {T.quaternion().x(), T.quaternion().y(), T.quaternion().z(), T.quaternion().w()}}};
  }
  j["matches"] = nlohmann::json::array();
  const Pose T_bim_map = b.alignment.T_map_bim.Inverse();
  for (const slam::WallMatch& m : b.matches) {
    nlohmann::json e = {{"map_wall", m.wall}, {"bim_wall", m.bim_wall}, {"face", m.side},
                        {"d_plane", m.d_plane}, {"d_lat", m.d_lat}, {"score", m.score}};
    const bim::Wall* w = prior.FindWall(m.bim_wall);
    for (const slam::MapWall& mw : result.walls) {
      if (mw.id != m.wall || !w) continue;
      const Plane seen = mw.plane_w.Transformed(T_bim_map);
      const Plane planned = w->face(m.side);
      const Eigen::Vector3d centre = T_bim_map * mw.Centre(Eigen::Vector3d::UnitZ());
      e["deviation"] = {{"offset_m", planned.SignedDistance(centre)},
                        {"angle_deg", std::acos(std::clamp(seen.normal().dot(planned.normal()), -1.0, 1.0)) * 180.0 / M_PI}};
    }
    j["matches"].push_back(e);
  }
  return j.dump(2) + "\n";
}

}  // namespace

RunResult RunScenario(const Scenario& s, const std::string& mode, int run_index, const sim::EmbreeDevice& device,
                      const sim::WorkerPool& pool, const std::string& out_dir, const Progress& progress) {
  const Setup setup = Build(s);
  const std::uint64_t seed = s.seed + static_cast<std::uint64_t>(run_index);
  // The prior handed to the SLAM: the plan with walls omitted and moved (recorded per wall).
  bim::Model prior = bim::Omit(setup.plan, s.prior_omit, s.prior_seed);
  // The two walls the user names for the initial alignment are walls of the prior they hold:
  // omission never takes them (the paper's omission robustness is about the other walls).
  const std::vector<std::string> init_walls =
      s.init_walls.empty() ? WallsSeenEarly(setup.plan, setup.trajectory, s.sensor) : s.init_walls;
  for (const std::string& id : init_walls) {
    const bim::Wall* w = setup.plan.FindWall(id);
    if (!w || prior.FindWall(id)) continue;
    prior.walls.push_back(*w);
    for (bim::WallPerturbation& p : prior.perturbation) {
      if (p.id == id) p.omitted = false;
    }
  }
  if (s.prior_deviation.max_offset_m > 0.0 || s.prior_deviation.max_angle_rad > 0.0) {
    prior = bim::Deviate(prior, s.prior_deviation.max_offset_m, s.prior_deviation.max_angle_rad, s.prior_seed ^ 0x9e3779b97f4a7c15ull);
  }
  sim::RenderOptions options;
  options.profile = s.sensor;
  const sim::Renderer renderer(setup.scene, options, device, pool);
  sim::SimulatorSource source(renderer, setup.trajectory, seed, 0, s.timing);
  slam::SystemOptions slam_options = s.slam;
  slam_options.bim.init_walls = init_walls;
  auto peer = MakePeer(mode, source.camera(), slam_options, /*labelled=*/true, &prior);
  const PeerRun run = RunPeer(source, *peer, 0, progress);
  RunResult r;
  r.scenario = s.name;
  r.mode = mode;
  r.seed = seed;
  r.path_length_m = setup.trajectory.PathLength();
  r.duration_s = (setup.trajectory.end_ns() - setup.trajectory.start_ns()) * 1e-9;
  const std::optional<AteResult> ate = Score(run, &r);
  // A SLAM mode's map in the ground-truth frame: the anchor and alignment of its trajectory.
  std::vector<Eigen::Vector3d> map_w;
  const auto* slam_mode = dynamic_cast<const SlamMode*>(peer.get());
  if (slam_mode && slam_mode->result()) {
    const Pose T_w_estimate = ate ? ate->T_reference_estimate : Pose();
    for (const Eigen::Vector3d& p : slam_mode->MapPoints(run.truth.empty() ? Pose() : run.truth.front().T_w_c)) {
      map_w.push_back(T_w_estimate * p);
    }
    // Map points farther than 0.5 m from any wall face are clutter, furniture or the floor (the
    // walls are what the BIM can judge); they are counted out of the RMSE, and the inlier
    // fraction in metrics.json says how many that was.
    MapErrorOptions map_options;
    map_options.max_distance_m = 0.5;
    const MapScores map_scores = ScoreMap(map_w, setup.scene, Pose(), {}, map_options);
    r.map_error_bim = map_scores.bim;
    r.map_error_as_built = map_scores.as_built;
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
    if (slam_mode && slam_mode->result()->bim && slam_mode->result()->bim->aligned) {
      ViewModel view;
      view.half_fov_rad = std::atan2(0.5 * source.camera().width, source.camera().fx);
      view.max_range_m = s.sensor.depth.dropout_start_m;
      const std::vector<WallDeviation> deviations =
          Deviations(*slam_mode->result(), prior, slam_mode->BimFrameTrajectory(), view);
      WriteFileAtomically((fs::path(out_dir) / "deviations.json").string(), DeviationsJson(deviations));
      marks = DeviationMarks(deviations, prior, *slam_mode->result());
    }
    WritePlanOverlay(setup.plan, run.truth, run.estimate, ate ? ate->T_reference_estimate : Pose(),
                     (fs::path(out_dir) / "plan_overlay.png").string(), marks);
    if (ate) WriteAteOverTime(*ate, s.name + " " + mode, (fs::path(out_dir) / "ate_over_time.png").string());
    OverviewContent overview{&setup.scene, &setup.plan, map_w, {}, {}, s.name + " " + mode};
    overview.paths = {TrajectoryPath(run.truth, Pose(), {0, 160, 0}, "ground truth"),
                      TrajectoryPath(run.estimate, ate ? ate->T_reference_estimate : Pose(), {220, 30, 30},
                                     "estimate (aligned)")};
    WriteOverview(overview, (fs::path(out_dir) / "overview.png").string());
    if (slam_mode && slam_mode->result()->bim) {
      WriteFileAtomically((fs::path(out_dir) / "bim_matches.json").string(),
                          BimMatchesJson(*slam_mode->result(), prior, slam_options.bim.init_walls));
    }
    if (slam_mode) {
      WriteFileAtomically((fs::path(out_dir) / "frames.csv").string(), slam_mode->ReportsCsv());
      WritePointCloudPly((fs::path(out_dir) / "map.ply").string(), map_w);
    }
  }
  return r;
}

std::string SummaryMarkdown(const std::vector<RunResult>& results) {
  std::vector<std::string> scenarios, modes;
  std::map<std::pair<std::string, std::string>, std::vector<const RunResult*>> cells;
  for (const RunResult& r : results) {
    if (std::find(scenarios.begin(), scenarios.end(), r.scenario) == scenarios.end()) scenarios.push_back(r.scenario);
    if (std::find(modes.begin(), modes.end(), r.mode) == modes.end()) modes.push_back(r.mode);
    cells[{r.scenario, r.mode}].push_back(&r);
  }
  // Mean ATE over the runs that did not fail; a cell fails when most of its runs did.
  const auto mean_ate = [&](const std::string& sc, const std::string& mo) -> std::optional<double> {
    const auto it = cells.find({sc, mo});
    if (it == cells.end()) return std::nullopt;
    double sum = 0.0;
    size_t ok = 0;
    for (const RunResult* r : it->second) {
      if (!r->failed() && r->ate_rmse_m) {
        sum += *r->ate_rmse_m;
        ++ok;
      }
    }
    if (ok == 0 || 2 * ok < it->second.size()) return std::nullopt;
    return sum / ok;
  };
  std::ostringstream md;
  md << "ATE RMSE in mm (mean over runs; - = tracked on less than half the frames)\n\n| scenario |";
  for (const std::string& m : modes) md << ' ' << m << " |";
  md << "\n|---|";
  for (size_t i = 0; i < modes.size(); ++i) md << "---|";
  md << '\n';
  for (const std::string& sc : scenarios) {
    std::optional<double> best;
    for (const std::string& m : modes) {
      const auto v = mean_ate(sc, m);
      if (v && (!best || *v < *best)) best = v;
    }
    md << "| " << sc << " |";
    for (const std::string& m : modes) {
      const auto v = mean_ate(sc, m);
      if (!v) {
        md << " - |";
      } else if (best && *v == *best && modes.size() > 1) {
        md << " **" << Millimetres(v) << "** |";
      } else {
        md << ' ' << Millimetres(v) << " |";
      }
    }
    md << '\n';
  }
  return md.str();
}

void WriteSummary(const std::vector<RunResult>& results, const std::string& out_dir) {
  fs::create_directories(out_dir);
  WriteFileAtomically((fs::path(out_dir) / "summary.md").string(), SummaryMarkdown(results));
  std::ostringstream csv;
  csv << "scenario,mode,seed,frames,tracked_fraction,ate_rmse_m,rpe_m_per_m,fps,ate_bim_frame_rmse_m,map_rmse_m,"
         "wall_precision,wall_precision_coplanar,wall_match_rate\n";
  const auto cell = [](const std::optional<double>& v) { return v ? std::to_string(*v) : std::string(); };
  for (const RunResult& r : results) {
    const bool mapped = r.map_error_bim && r.map_error_bim->valid();
    const auto& m = r.wall_matching;
    csv << r.scenario << ',' << r.mode << ',' << r.seed << ',' << r.frames << ',' << r.tracked_fraction << ','
        << cell(r.ate_rmse_m) << ',' << cell(r.rpe_m_per_m) << ',' << r.fps << ',' << cell(r.ate_bim_frame_rmse_m) << ','
        << (mapped ? std::to_string(r.map_error_bim->stats.rmse) : "") << ',' << (m ? cell(m->precision) : "") << ','
        << (m ? cell(m->precision_coplanar) : "") << ',' << (m ? cell(m->match_rate) : "") << '\n';
  }
  WriteFileAtomically((fs::path(out_dir) / "summary.csv").string(), csv.str());
}

}  // namespace bimslam::bench
