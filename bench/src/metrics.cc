#include "bimslam/bench/metrics.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <utility>
#include <vector>

#include "bimslam/bench/runner.h"

namespace bimslam::bench {
namespace {

using nlohmann::json;

template <typename T>
json NullOr(const std::optional<T>& v) {
  return v ? json(*v) : json(nullptr);
}

json MapJson(const std::optional<MapError>& e) {
  if (!e) return nullptr;
  const bool valid = e->valid();
  return {{"points", e->points},
          {"inliers", e->inliers},
          {"inlier_fraction", e->inlier_fraction},
          {"rmse_m", valid ? json(e->stats.rmse) : json(nullptr)},
          {"mean_m", valid ? json(e->stats.mean) : json(nullptr)},
          {"median_m", valid ? json(e->stats.median) : json(nullptr)},
          {"max_m", valid ? json(e->stats.max) : json(nullptr)}};
}

json SequenceJson(const std::optional<SequenceStats>& q) {
  if (!q) return nullptr;
  return {{"walls_in_view", q->walls_in_view.size()},
          {"walls", q->walls_in_view},
          {"spaces", q->spaces.size()},
          {"space_names", q->spaces},
          {"area_m2", q->area_m2}};
}

json WallId(const std::optional<size_t>& index, const bim::Model* plan) {
  if (!index || !plan || *index >= plan->walls.size()) return nullptr;
  return plan->walls[*index].id;
}

json WallMatchingJson(const std::optional<WallMatchingResult>& m, const bim::Model* plan) {
  if (!m) {
    return {{"precision", nullptr},
            {"precision_coplanar", nullptr},
            {"match_rate", nullptr},
            {"detected", nullptr},
            {"matched", nullptr},
            {"correct", nullptr},
            {"correct_coplanar", nullptr},
            {"matched_spread", nullptr},
            {"matched_not_a_wall", nullptr},
            {"walls", nullptr}};
  }
  json walls = json::array();
  for (const WallMatchOutcome& o : m->walls) {
    const WallMatchRecord& r = o.record;
    walls.push_back({{"detected_id", r.detected_id},
                     {"truth_wall", NullOr(r.truth_wall)},
                     {"truth_wall_id", WallId(r.truth_wall, plan)},
                     {"truth_face", r.truth_face},
                     {"plane_wall_id", WallId(r.plane_wall ? r.plane_wall : r.truth_wall, plan)},
                     {"plane_face", r.plane_wall ? r.plane_face : r.truth_face},
                     {"predicted_wall", NullOr(r.predicted_wall)},
                     {"predicted_wall_id", WallId(r.predicted_wall, plan)},
                     {"predicted_face", r.predicted_face},
                     {"matched", o.matched},
                     {"correct", o.correct},
                     {"correct_coplanar", o.correct_coplanar}});
  }
  return {{"precision", NullOr(m->precision)},
          {"precision_coplanar", NullOr(m->precision_coplanar)},
          {"match_rate", NullOr(m->match_rate)},
          {"detected", m->detected},
          {"matched", m->matched},
          {"correct", m->correct},
          {"correct_coplanar", m->correct_coplanar},
          {"matched_spread", m->matched_spread},
          {"matched_not_a_wall", m->matched_not_a_wall},
          {"walls", walls}};
}

json StatsJson(const ErrorStats& s) {
  if (s.count == 0) return {{"mean", nullptr}, {"median", nullptr}, {"max", nullptr}};
  return {{"mean", s.mean}, {"median", s.median}, {"max", s.max}};
}

json FaceJson(const std::optional<WallFace>& face, const bim::Model* plan) {
  if (!face) return {{"wall", nullptr}, {"wall_id", nullptr}, {"face", nullptr}};
  return {{"wall", face->first}, {"wall_id", WallId(face->first, plan)}, {"face", face->second}};
}

json WallDetectionJson(const std::optional<WallDetectionResult>& d, const std::optional<DetectionTolerance>& t) {
  if (!d || !t) return nullptr;
  return {{"precision", NullOr(d->precision)},
          {"recall", NullOr(d->recall)},
          {"frames", d->frames},
          {"detections", d->detections},
          {"true_positives", d->true_positives},
          {"false_positives",
           {{"not_a_wall", d->not_a_wall},
            {"wrong_plane", d->wrong_plane},
            {"not_a_wall_by_label", d->not_a_wall_by_label}}},
          {"faces_in_view", d->faces_in_view},
          {"faces_found", d->faces_found},
          {"tolerance",
           {{"noise_per_m", t->noise_per_m},
            {"band_sigmas", t->band_sigmas},
            {"min_offset_m", t->min_offset_m},
            {"lever_arm_m", t->lever_arm_m},
            {"max_angle_deg", t->max_angle_deg},
            {"min_label_share", t->min_label_share},
            {"min_face_pixels", t->min_face_pixels},
            {"max_depth_m", t->max_depth_m}}}};
}

// A wall's votes as shares by label: "<BIM id>/+1" (or "/-1") for a wall face, else what the
// pixels were (furniture, wall_edge, ...), largest first.
json VoteShares(const std::map<std::int64_t, int>& votes, const bim::Model* plan) {
  double total = 0.0;
  for (const auto& [key, n] : votes) total += n;
  std::vector<std::pair<int, std::string>> shares;
  for (const auto& [key, n] : votes) {
    std::string label = NonFaceLabelOfVoteKey(key);
    if (const std::optional<WallFace> f = WallFaceOfVoteKey(key)) {
      const json id = WallId(f->first, plan);
      label = (id.is_null() ? std::to_string(f->first) : id.get<std::string>()) + (f->second > 0 ? "/+1" : "/-1");
    }
    shares.emplace_back(-n, label);
  }
  std::sort(shares.begin(), shares.end());
  json out = json::array();
  for (const auto& [minus_n, label] : shares) out.push_back({{"label", label}, {"share", -minus_n / total}});
  return out;
}

json MapWallPlanesJson(const std::optional<MapWallPlaneErrors>& m, const bim::Model* plan) {
  if (!m) return nullptr;
  json unlabelled = json::array();
  for (const UnlabelledMapWall& u : m->unlabelled_walls) {
    unlabelled.push_back({{"map_wall", u.map_wall},
                          {"label", u.label},
                          {"observations", u.observations},
                          {"length_m", u.length_m},
                          {"stable", u.stable},
                          {"votes", VoteShares(u.votes, plan)}});
  }
  json walls = json::array();
  for (const MapWallPlaneError& e : m->scored) {
    json w = {{"map_wall", e.map_wall}, {"label_share", e.label_share}, {"observations", e.observations},
              {"length_m", e.length_m}, {"stable", e.stable},           {"angle_deg", e.angle_deg},
              {"offset_m", e.offset_m}};
    w.update(FaceJson(e.face, plan));
    w["votes"] = VoteShares(e.votes, plan);
    walls.push_back(w);
  }
  return {{"walls", m->walls},
          {"unlabelled", m->unlabelled},
          {"unlabelled_by_label", m->unlabelled_by_label},
          {"scored", m->scored.size()},
          {"stable", m->stable_angle_deg.count},
          {"angle_deg", StatsJson(m->angle_deg)},
          {"offset_m", StatsJson(m->offset_m)},
          {"stable_angle_deg", StatsJson(m->stable_angle_deg)},
          {"stable_offset_m", StatsJson(m->stable_offset_m)},
          {"per_wall", walls},
          {"unlabelled_walls", unlabelled}};
}

json ScoredLoopsJson(const std::vector<ScoredLoop>& scored) {
  json loops = json::array();
  for (const ScoredLoop& s : scored) {
    loops.push_back({{"t_s", s.t_s},
                     {"loop_t_s", s.loop_t_s},
                     {"inliers", s.inliers},
                     {"correction_m", s.correction_m},
                     {"correction_deg", s.correction_deg},
                     {"error_m", NullOr(s.error_m)},
                     {"error_deg", NullOr(s.error_deg)},
                     {"correct", s.correct}});
  }
  return loops;
}

json LoopsJson(const std::optional<LoopScore>& l) {
  if (!l) return nullptr;
  return {{"detected", l->detected},
          {"verified", l->verified},
          {"accepted", l->accepted},
          {"correct", l->correct},
          {"false", l->false_loops},
          {"precision", NullOr(l->Precision())},
          {"refused_correct", l->refused_correct},
          {"refused_false", l->refused_false},
          {"points_fused", l->points_fused},
          {"queries", l->queries},
          {"query_ms_mean", l->query_ms_mean},
          {"pose_graph_ms_mean", l->pose_graph_ms_mean},
          {"correction_ms_mean", l->correction_ms_mean},
          {"per_loop", ScoredLoopsJson(l->loops)},
          {"refused", ScoredLoopsJson(l->refused)},
          {"merge_detected", l->merge_detected},
          {"merge_verified", l->merge_verified},
          {"merges", l->merges.size()},
          {"merges_correct", l->merges_correct},
          {"merges_false", l->merges_false},
          {"refused_merges_correct", l->refused_merges_correct},
          {"refused_merges_false", l->refused_merges_false},
          {"maps_at_end", l->maps_at_end},
          {"per_merge", ScoredLoopsJson(l->merges)},
          {"refused_merges", ScoredLoopsJson(l->refused_merges)}};
}

json MapsJson(const RunResult& r) {
  if (!r.ate_within_maps_rmse_m) return nullptr;
  json maps = json::array();
  for (const MapAte& m : r.ate_per_map) {
    maps.push_back({{"start_s", m.start_s}, {"end_s", m.end_s}, {"poses", m.poses}, {"ate_rmse_m", m.rmse_m}});
  }
  return maps;
}

}  // namespace

std::string MetricsJson(const RunResult& r, const bim::Model* plan) {
  const json map_rmse = r.map_error_bim && r.map_error_bim->valid() ? json(r.map_error_bim->stats.rmse) : json(nullptr);
  const json dense_rmse =
      r.dense_error_bim && r.dense_error_bim->valid() ? json(r.dense_error_bim->stats.rmse) : json(nullptr);
  const json metrics = {{"version", BIMSLAM_VERSION},
                        {"scenario", r.scenario},
                        {"mode", r.mode},
                        {"seed", r.seed},
                        {"frames", r.frames},
                        {"tracked_fraction", r.tracked_fraction},
                        {"failed", r.failed()},
                        {"ate_rmse_m", NullOr(r.ate_rmse_m)},
                        {"ate_bim_frame_rmse_m", NullOr(r.ate_bim_frame_rmse_m)},
                        {"rpe_m_per_m", NullOr(r.rpe_m_per_m)},
                        {"ate_within_maps_rmse_m", NullOr(r.ate_within_maps_rmse_m)},
                        {"maps", MapsJson(r)},
                        {"loops", LoopsJson(r.loops)},
                        {"map_rmse_m", map_rmse},
                        {"dense_map_rmse_m", dense_rmse},
                        {"map",
                         {{"bim", MapJson(r.map_error_bim)},
                          {"as_built", MapJson(r.map_error_as_built)},
                          {"dense_bim", MapJson(r.dense_error_bim)},
                          {"dense_as_built", MapJson(r.dense_error_as_built)},
                          {"dense_keyframes", NullOr(r.dense_keyframes)}}},
                        {"wall_detection", WallDetectionJson(r.wall_detection, r.detection_tolerance)},
                        {"map_wall_planes", MapWallPlanesJson(r.map_wall_planes, plan)},
                        {"wall_matching", WallMatchingJson(r.wall_matching, plan)},
                        {"path_length_m", r.path_length_m},
                        {"duration_s", r.duration_s},
                        {"sequence", SequenceJson(r.sequence)},
                        {"gravity", NullOr(r.gravity)},
                        {"runtime",
                         {{"fps", r.fps},
                          {"align_ms", NullOr(r.runtime.align_ms)},
                          {"match_ms_mean", NullOr(r.runtime.match_ms_mean)},
                          {"relabel_ms_mean", NullOr(r.runtime.relabel_ms_mean)},
                          {"opt_ms_mean", NullOr(r.runtime.opt_ms_mean)},
                          {"opt_calls", NullOr(r.runtime.opt_calls)},
                          {"extract_ms_mean", NullOr(r.runtime.extract_ms_mean)},
                          {"track_ms_mean", NullOr(r.runtime.track_ms_mean)},
                          {"segment_ms_mean", NullOr(r.runtime.segment_ms_mean)},
                          {"detect_ms_mean", NullOr(r.runtime.detect_ms_mean)},
                          {"local_ba_ms_mean", NullOr(r.runtime.local_ba_ms_mean)},
                          {"local_ba_refused", NullOr(r.runtime.local_ba_refused)}}}};
  return metrics.dump(2) + "\n";
}

}  // namespace bimslam::bench
