#include "loop/loop_closer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "backend/pose_graph.h"
#include "frontend/matcher.h"
#include "local_mapper.h"
#include "loop/geometric_check.h"

namespace bimslam::slam {
namespace {

using Clock = std::chrono::steady_clock;

double MillisecondsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// Keyframes on each side of a loop whose points are fused (the best covisible of either end).
constexpr int kFuseNeighbours = 10;

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

Eigen::Vector3d CameraPoint(const Keypoint& k, const PinholeIntrinsics& in) {
  return Eigen::Vector3d((k.uv_undistorted.x() - in.cx) / in.fx * k.depth,
                         (k.uv_undistorted.y() - in.cy) / in.fy * k.depth, k.depth);
}

double AngleDeg(const Pose& T) { return Eigen::AngleAxisd(T.quaternion()).angle() * kRadToDeg; }

// The information of every pose-graph edge: the tracking's prior on a relative keyframe pose
// (the structural optimisation's). One weight for all edges spreads a loop's error evenly
// over the links of the loop.
Eigen::Matrix<double, 6, 6> EdgeInformation() {
  Eigen::Matrix<double, 6, 1> d;
  const double t = 1.0 / (kStructurePriorSigmaT * kStructurePriorSigmaT);
  const double r = 1.0 / (kStructurePriorSigmaR * kStructurePriorSigmaR);
  d << t, t, t, r, r, r;
  return d.asDiagonal();
}

// The keypoints of `candidate` and `current` matched by descriptor (through the candidate's
// points), both with depth, as 3-D points in the two cameras (a: candidate, b: current).
std::vector<PointPair> MatchedPairs(const KeyFrame& candidate, const KeyFrame& current, const Map& map,
                                    const PinholeIntrinsics& intrinsics, const ScalePyramid& pyramid) {
  int matched = 0;
  const std::vector<PointId> matches =
      MatchByDescriptor(candidate.features, candidate.points, current.features, 0.75, &matched);
  std::vector<PointPair> pairs;
  for (size_t i = 0; i < matches.size(); ++i) {
    const MapPoint* p = matches[i] == kNoId ? nullptr : map.point(matches[i]);
    if (!p) continue;
    const auto in_candidate = p->observations.find(candidate.id);
    if (in_candidate == p->observations.end()) continue;
    const Keypoint& ka = candidate.features.keypoints[in_candidate->second];
    const Keypoint& kb = current.features.keypoints[i];
    if (!ka.has_depth() || !kb.has_depth()) continue;
    pairs.push_back(
        {CameraPoint(ka, intrinsics), CameraPoint(kb, intrinsics), pyramid.scale[ka.octave], pyramid.scale[kb.octave]});
  }
  return pairs;
}

// The pairs a motion hypothesis T_b_a (a: the candidate's camera, b: the current one) finds:
// the points of the candidate's neighbourhood (itself and its best covisible keyframes, in
// `candidate_map`) projected into the current keyframe, each matched by descriptor near its
// projection at its predicted scale, to a keypoint with depth. The loop's two keyframes share
// few descriptor matches where keypoints are few, while their neighbourhoods' points seen
// from the current camera are many: the verification counts those.
std::vector<PointPair> GuidedPairs(const KeyFrame& candidate, const Map& candidate_map, const KeyFrame& current,
                                   const Pose& T_b_a, const PinholeIntrinsics& intrinsics, const ScalePyramid& pyramid,
                                   double radius_px) {
  const Pose T_b_w = T_b_a * candidate.T_c_w;  // the candidate map's world into the current camera
  const Eigen::Vector3d centre = T_b_w.Inverse().translation();
  std::vector<KeyFrameId> side{candidate.id};
  for (KeyFrameId id : candidate_map.BestCovisible(candidate.id, kFuseNeighbours)) side.push_back(id);
  std::set<PointId> considered;
  std::vector<ProjectedPoint> points;
  for (KeyFrameId id : side) {
    const KeyFrame* kf = candidate_map.keyframe(id);
    if (!kf) continue;
    for (PointId pid : kf->points) {
      const MapPoint* p = pid == kNoId ? nullptr : candidate_map.point(pid);
      if (!p || !considered.insert(pid).second) continue;
      Eigen::Vector2d uv;
      if (!ProjectToPixel(T_b_w * p->p_w, intrinsics, &uv)) continue;
      points.push_back(AtPredictedScale(*p, (p->p_w - centre).norm(), pyramid, radius_px));
    }
  }
  std::vector<PointId> matches(current.features.size(), kNoId);
  ProjectionSearch search;
  search.max_distance = kDescriptorLow;
  SearchByProjection(current.features, T_b_w, intrinsics, points, search, &matches);
  std::vector<PointPair> pairs;
  for (size_t i = 0; i < matches.size(); ++i) {
    const MapPoint* p = matches[i] == kNoId ? nullptr : candidate_map.point(matches[i]);
    const Keypoint& kb = current.features.keypoints[i];
    if (!p || !kb.has_depth()) continue;
    // The map point stands in for its observation in the candidate's camera (its sigma: the
    // finest level's, a fused point being at least as well placed as one measurement).
    pairs.push_back({candidate.T_c_w * p->p_w, CameraPoint(kb, intrinsics), 1.0, pyramid.scale[kb.octave]});
  }
  return pairs;
}

// The descriptors of a keyframe's features that have map points (what the databases store).
std::vector<Descriptor> PointDescriptors(const KeyFrame& kf) {
  std::vector<Descriptor> descriptors;
  for (size_t j = 0; j < kf.points.size(); ++j) {
    if (kf.points[j] != kNoId) descriptors.push_back(kf.features.descriptors[j]);
  }
  return descriptors;
}

// The way through a map's keyframes with ids in [from, to], in id order (the order they were
// made in): its length, and how far the losses on it let the map be off beyond its drift. A
// keyframe on the way that started after a loss, at the pose the gyro carried the camera to, is
// placed only to its propagation bound (KeyFrame::propagated_sigma_m), as a merge's maps are to
// their gaps' reach.
struct Way {
  double length_m = 0.0, gaps_m = 0.0;
  void Add(const Way& w) {
    length_m += w.length_m;
    gaps_m += w.gaps_m;
  }
};
Way WayThrough(const Map& map, KeyFrameId from, KeyFrameId to) {
  Way way;
  const KeyFrame* previous = nullptr;
  for (auto it = map.keyframes().lower_bound(from); it != map.keyframes().end() && it->first <= to; ++it) {
    if (previous) {
      way.length_m += (it->second.Centre() - previous->Centre()).norm();
      way.gaps_m += it->second.propagated_sigma_m;
    }
    previous = &it->second;
  }
  return way;
}

}  // namespace

LoopCloser::LoopCloser(const LoopOptions& options, const PinholeIntrinsics& intrinsics, const ScalePyramid& pyramid,
                       int solver_threads)
    : options_(options), intrinsics_(intrinsics), pyramid_(pyramid), solver_threads_(solver_threads) {}

void LoopCloser::Reset() {
  places_ = KeyFrameDatabase();
  groups_.clear();
  merge_groups_.clear();
}

void LoopCloser::Archive(const Map& map, int index) {
  if (!options_.merge_maps) return;
  for (const auto& [id, kf] : map.keyframes()) {
    if (!old_places_.Contains(id)) old_places_.Add(id, index, PointDescriptors(kf));
  }
}

LoopReport LoopCloser::Report() const {
  LoopReport r = report_;
  if (r.queries > 0) r.query_ms_mean = query_ms_sum_ / r.queries;
  if (r.accepted > 0) {
    r.pose_graph_ms_mean = pose_graph_ms_sum_ / r.accepted;
    r.correction_ms_mean = correction_ms_sum_ / r.accepted;
  }
  return r;
}

std::vector<PlaceCandidate> LoopCloser::ConsistentCandidates(
    const std::function<const KeyFrame*(const PlaceCandidate&)>& keyframe,
    const std::vector<PlaceCandidate>& candidates, std::vector<Group>* groups) const {
  // Each candidate's group continues the longest run of the last keyframe's groups it shares a
  // keyframe with.
  std::vector<Group> next;
  std::vector<PlaceCandidate> consistent;
  for (const PlaceCandidate& c : candidates) {
    const KeyFrame* kf = keyframe(c);
    if (!kf) continue;
    Group g;
    g.keyframes.insert(c.keyframe);
    for (const auto& [other, weight] : kf->covisibility) g.keyframes.insert(other);
    int previous = 0;
    for (const Group& old : *groups) {
      const bool shares = std::any_of(g.keyframes.begin(), g.keyframes.end(),
                                      [&](KeyFrameId id) { return old.keyframes.count(id) > 0; });
      if (shares) previous = std::max(previous, old.consistency);
    }
    g.consistency = previous + 1;
    if (g.consistency >= options_.consistency) consistent.push_back(c);
    next.push_back(std::move(g));
  }
  *groups = std::move(next);
  return consistent;
}

bool LoopCloser::LooksLikeDrift(const Map& map, KeyFrameId candidate, KeyFrameId current, const Pose& T_cur_w_new,
                                double* moved_m, double* turned_deg) const {
  const KeyFrame& kf = *map.keyframe(current);
  *moved_m = (T_cur_w_new.Inverse().translation() - kf.Centre()).norm();
  *turned_deg = AngleDeg(T_cur_w_new * kf.T_c_w.Inverse());
  const Way way = WayThrough(map, candidate, current);
  return WithinDrift(*moved_m, *turned_deg, way.length_m, options_.drift_bound_counts_gaps ? way.gaps_m : 0.0);
}

bool LoopCloser::WithinDrift(double moved_m, double turned_deg, double path_m, double reach_m) const {
  return moved_m <= options_.max_drift_ratio * path_m + options_.drift_slack_m + reach_m &&
         turned_deg <= options_.max_drift_deg_per_m * path_m + options_.drift_slack_deg;
}

bool LoopCloser::Process(KeyFrameId kf_id, Map& map, std::mutex& mutex,
                         const std::function<void(const LoopCorrection&)>& on_corrected) {
  const auto t0 = Clock::now();
  std::vector<Verification> verifications;
  {
    std::lock_guard<std::mutex> lock(mutex);
    const KeyFrame* kf = map.keyframe(kf_id);
    if (!kf) return false;
    places_.Retain([&](KeyFrameId id) { return map.keyframe(id) != nullptr; });
    const std::vector<Descriptor> descriptors = PointDescriptors(*kf);
    PlaceQuery query;
    query.max_candidates = options_.max_candidates;
    query.min_votes = options_.min_votes;
    query.excluded.insert(kf_id);
    for (const auto& [other, weight] : kf->covisibility) query.excluded.insert(other);
    const auto min_age_ns = static_cast<std::int64_t>(options_.min_age_s * 1e9);
    for (const auto& [id, other] : map.keyframes()) {
      if (other.t_ns > kf->t_ns - min_age_ns) query.excluded.insert(id);
    }
    const std::vector<PlaceCandidate> candidates = places_.Query(descriptors, query);
    if (!places_.Contains(kf_id)) places_.Add(kf_id, 0, descriptors);
    ++report_.queries;
    const std::vector<PlaceCandidate> consistent =
        ConsistentCandidates([&](const PlaceCandidate& c) { return map.keyframe(c.keyframe); }, candidates, &groups_);
    if (!consistent.empty()) ++report_.detected;
    for (const PlaceCandidate& c : consistent) {
      std::vector<PointPair> pairs = MatchedPairs(*map.keyframe(c.keyframe), *kf, map, intrinsics_, pyramid_);
      if (static_cast<int>(pairs.size()) >= options_.min_matches) verifications.push_back({c, std::move(pairs)});
    }
  }
  // The geometric check unlocked: candidates in rank order, the first accepted wins.
  const std::optional<Verified> first = FirstVerified(
      verifications, options_.min_hypothesis_inliers, [&](const PlaceCandidate&) -> const Map& { return map; }, kf_id,
      map, mutex);
  query_ms_sum_ += MillisecondsSince(t0);
  if (!first) return false;
  const KeyFrameId candidate = first->candidate.keyframe;
  const GeometricCheckResult& verified = first->check;
  ++report_.verified;
  const auto t1 = Clock::now();

  LoopRecord record;
  const Pose T_cand_cur = verified.T_b_a.Inverse();  // a: the candidate, b: the current keyframe
  {
    std::lock_guard<std::mutex> lock(mutex);
    const KeyFrame* kf = map.keyframe(kf_id);
    const KeyFrame* cand = map.keyframe(candidate);
    if (!kf || !cand) return false;
    record.t_ns = kf->t_ns;
    record.loop_t_ns = cand->t_ns;
    record.T_loop_current = T_cand_cur;
    record.inliers = verified.inliers;
    const Pose T_cur_w_new = verified.T_b_a * cand->T_c_w;
    if (!LooksLikeDrift(map, candidate, kf_id, T_cur_w_new, &record.correction_m, &record.correction_deg)) {
      report_.refused.push_back(record);
      return false;
    }
  }
  double pose_graph_ms = 0.0;
  if (!Correct(kf_id, candidate, T_cand_cur, map, mutex, on_corrected, &pose_graph_ms)) return false;
  ++report_.accepted;
  report_.loops.push_back(record);
  pose_graph_ms_sum_ += pose_graph_ms;
  correction_ms_sum_ += MillisecondsSince(t1);
  // The place is closed: the runs that led to it start over.
  groups_.clear();
  return true;
}

bool LoopCloser::MergeLooksLikeDrift(const Map& map, KeyFrameId current, const Atlas& atlas, int old,
                                     KeyFrameId candidate, int current_index, const std::vector<double>& map_reach_m,
                                     const Pose& T_current_old, double* moved_m, double* turned_deg) const {
  // Where the verified motion puts the current keyframe in the older map's frame, against where
  // it is: the maps' frames differ by the drift since the candidate and the gaps' error.
  const Eigen::Vector3d centre = map.keyframe(current)->Centre();
  *moved_m = (T_current_old.Inverse() * centre - centre).norm();
  *turned_deg = AngleDeg(T_current_old);
  constexpr KeyFrameId kLast = std::numeric_limits<KeyFrameId>::max();
  Way way = WayThrough(atlas.at(old), candidate, kLast);
  for (auto it = atlas.upper_bound(old); it != atlas.end() && it->first < current_index; ++it) {
    way.Add(WayThrough(it->second, 0, kLast));
  }
  way.Add(WayThrough(map, 0, current));
  double reach_m = options_.drift_bound_counts_gaps ? way.gaps_m : 0.0;
  for (int k = old + 1; k <= current_index; ++k) {
    reach_m += k < static_cast<int>(map_reach_m.size()) ? map_reach_m[k] : std::numeric_limits<double>::infinity();
  }
  return WithinDrift(*moved_m, *turned_deg, way.length_m, reach_m);
}

std::optional<MergeOutcome> LoopCloser::Merge(KeyFrameId kf_id, Map& map, int current, Atlas& atlas,
                                              const std::vector<double>& map_reach_m, std::mutex& mutex,
                                              const std::function<void(const MergeOutcome&)>& on_merged) {
  if (!options_.merge_maps) return std::nullopt;
  const auto t0 = Clock::now();
  std::vector<Verification> verifications;
  {
    std::lock_guard<std::mutex> lock(mutex);
    const KeyFrame* kf = map.keyframe(kf_id);
    if (!kf || atlas.empty() || old_places_.size() == 0) return std::nullopt;
    PlaceQuery query;
    query.max_candidates = options_.max_candidates;
    query.min_votes = options_.min_votes;
    const std::vector<PlaceCandidate> candidates = old_places_.Query(PointDescriptors(*kf), query);
    const auto keyframe_of = [&](const PlaceCandidate& c) -> const KeyFrame* {
      const auto it = atlas.find(c.map);
      return it == atlas.end() ? nullptr : it->second.keyframe(c.keyframe);
    };
    const std::vector<PlaceCandidate> consistent = ConsistentCandidates(keyframe_of, candidates, &merge_groups_);
    if (!consistent.empty()) ++report_.merge_detected;
    for (const PlaceCandidate& c : consistent) {
      std::vector<PointPair> pairs = MatchedPairs(*keyframe_of(c), *kf, atlas.at(c.map), intrinsics_, pyramid_);
      if (static_cast<int>(pairs.size()) >= options_.merge_min_matches) verifications.push_back({c, std::move(pairs)});
    }
  }
  const std::optional<Verified> first = FirstVerified(
      verifications, options_.merge_min_hypothesis_inliers,
      [&](const PlaceCandidate& c) -> const Map& { return atlas.at(c.map); }, kf_id, map, mutex);
  query_ms_sum_ += MillisecondsSince(t0);
  if (!first) return std::nullopt;
  const PlaceCandidate* candidate = &first->candidate;
  const GeometricCheckResult& verified = first->check;
  ++report_.merge_verified;

  std::lock_guard<std::mutex> lock(mutex);
  const KeyFrame* kf = map.keyframe(kf_id);
  const auto old = atlas.find(candidate->map);
  const KeyFrame* cand = old == atlas.end() ? nullptr : old->second.keyframe(candidate->keyframe);
  if (!kf || !cand) return std::nullopt;
  MergeOutcome outcome;
  outcome.merged = candidate->map;
  // p_current_w = T_kf_w^-1 T_b_a T_cand_w p_old_w (a: the candidate, b: the current keyframe).
  outcome.T_current_merged = kf->T_c_w.Inverse() * verified.T_b_a * cand->T_c_w;
  LoopRecord record;
  record.t_ns = kf->t_ns;
  record.loop_t_ns = cand->t_ns;
  record.T_loop_current = verified.T_b_a.Inverse();
  record.inliers = verified.inliers;
  record.merged_map = candidate->map;
  if (!MergeLooksLikeDrift(map, kf_id, atlas, candidate->map, candidate->keyframe, current, map_reach_m,
                           outcome.T_current_merged, &record.correction_m, &record.correction_deg)) {
    report_.refused_merges.push_back(record);
    return std::nullopt;
  }
  // The older map's keyframes leave its database for the current map's.
  for (const auto& [id, other] : old->second.keyframes()) {
    old_places_.Remove(id);
    if (!places_.Contains(id)) places_.Add(id, 0, PointDescriptors(other));
  }
  map.Absorb(std::move(old->second), outcome.T_current_merged);
  atlas.erase(old);
  report_.points_fused += FuseAcrossLoop(kf_id, candidate->keyframe, map);
  report_.merges.push_back(record);
  merge_groups_.clear();
  groups_.clear();
  if (on_merged) on_merged(outcome);
  return outcome;
}

bool LoopCloser::Correct(KeyFrameId kf_id, KeyFrameId candidate, const Pose& T_cand_cur, Map& map, std::mutex& mutex,
                         const std::function<void(const LoopCorrection&)>& on_corrected, double* pose_graph_ms) {
  PoseGraphProblem problem;
  LoopCorrection rigid;
  {
    std::lock_guard<std::mutex> lock(mutex);
    const KeyFrame* kf = map.keyframe(kf_id);
    const KeyFrame* cand = map.keyframe(candidate);
    if (!kf || !cand) return false;
    const Eigen::Matrix<double, 6, 6> information = EdgeInformation();
    // The edges hold the relative poses as tracking and mapping left them.
    std::set<std::pair<KeyFrameId, KeyFrameId>> linked;
    const auto add = [&](const KeyFrame& a, const KeyFrame& b, PoseGraphEdge::Kind kind, const Pose& T_i_j) {
      if (a.id == b.id || !linked.insert(std::minmax(a.id, b.id)).second) return;
      problem.edges.push_back({a.id, b.id, T_i_j, information, kind});
    };
    const KeyFrame* previous = nullptr;
    for (const auto& [id, other] : map.keyframes()) {
      // The spanning tree: the parent and the keyframe before (as StructureEdges links them).
      if (const KeyFrame* parent = other.parent == kNoId ? nullptr : map.keyframe(other.parent)) {
        const KeyFrame& first = parent->id < id ? *parent : other;
        const KeyFrame& second = parent->id < id ? other : *parent;
        add(first, second, PoseGraphEdge::Kind::kOdometry, LinkMeasurement(first, second));
      }
      if (previous) add(*previous, other, PoseGraphEdge::Kind::kOdometry, LinkMeasurement(*previous, other));
      previous = &other;
    }
    for (const auto& [id, other] : map.keyframes()) {
      for (const auto& [neighbour, weight] : other.covisibility) {
        const KeyFrame* o = map.keyframe(neighbour);
        if (neighbour <= id || weight < options_.min_covisibility_edge || !o) continue;
        add(other, *o, PoseGraphEdge::Kind::kCovisibility, other.T_c_w * o->T_c_w.Inverse());
      }
    }
    // The loop edge as stiff as one step along the walk, which the covisibility edges make
    // several links in parallel: held by one base link, it would keep the share of the error
    // of those parallel links instead of about 1 / (loop length).
    const double links_per_step =
        static_cast<double>(problem.edges.size()) / std::max<size_t>(1, map.keyframes().size());
    problem.edges.push_back(
        {candidate, kf_id, T_cand_cur, std::max(1.0, links_per_step) * information, PoseGraphEdge::Kind::kLoop});
    problem.fixed = map.keyframes().begin()->first;

    // The current keyframe's neighbourhood (and keyframes made since) moves rigidly onto the
    // loop as measured, its points with it, so that the loop keyframe's points can be fused
    // into it where they project; the pose graph then starts from there.
    rigid.fallback = (T_cand_cur.Inverse() * cand->T_c_w).Inverse() * kf->T_c_w;
    std::set<KeyFrameId> moved{kf_id};
    for (KeyFrameId id : map.BestCovisible(kf_id, kFuseNeighbours)) moved.insert(id);
    for (auto it = map.keyframes().upper_bound(kf_id); it != map.keyframes().end(); ++it) moved.insert(it->first);
    std::set<KeyFrameId> loop_side{candidate};
    for (KeyFrameId id : map.BestCovisible(candidate, kFuseNeighbours)) loop_side.insert(id);
    for (KeyFrameId id : loop_side) moved.erase(id);
    for (const auto& [id, other] : map.keyframes()) rigid.T_new_old[id] = moved.count(id) ? rigid.fallback : Pose();
    ApplyCorrection(rigid, nullptr, map);
    if (on_corrected) on_corrected(rigid);
    report_.points_fused += FuseAcrossLoop(kf_id, candidate, map);
    for (const auto& [id, other] : map.keyframes()) {
      problem.T_c_w[id] = other.T_c_w;
      if (other.level_up) problem.level_ups[id] = *other.level_up;
    }
  }
  PoseGraphSettings settings;
  settings.iterations = options_.pose_graph_iterations;
  settings.threads = solver_threads_;
  const auto t0 = Clock::now();
  const PoseGraphResult result = OptimisePoseGraph(problem, settings);
  *pose_graph_ms = MillisecondsSince(t0);
  if (!result.usable) return false;

  std::lock_guard<std::mutex> lock(mutex);
  LoopCorrection correction;
  for (const auto& [id, T_new] : result.T_c_w) correction.T_new_old[id] = T_new.Inverse() * problem.T_c_w.at(id);
  correction.fallback = correction.Of(kf_id);
  // Walls were not moved with the neighbourhood: they take both steps at once.
  LoopCorrection total;
  for (const auto& [id, T] : correction.T_new_old) total.T_new_old[id] = T * rigid.Of(id);
  total.fallback = correction.fallback * rigid.fallback;
  ApplyCorrection(correction, &total, map);
  if (on_corrected) on_corrected(correction);
  return true;
}

void LoopCloser::ApplyCorrection(const LoopCorrection& correction, const LoopCorrection* walls, Map& map) const {
  for (const auto& [id, kf] : map.keyframes()) map.keyframe(id)->T_c_w = kf.T_c_w * correction.Of(id).Inverse();
  for (const auto& [id, p] : map.points()) {
    KeyFrameId reference = p.reference_keyframe;
    if (!map.keyframe(reference) && !p.observations.empty()) reference = p.observations.begin()->first;
    map.point(id)->p_w = correction.Of(reference) * p.p_w;
  }
  if (!walls) return;
  // Walls have no reference keyframe: each moves with the first keyframe that saw it.
  std::map<WallId, KeyFrameId> first_seen;
  for (const auto& [id, kf] : map.keyframes()) {
    for (const auto& [wall, observation] : kf.walls) first_seen.emplace(wall, id);
  }
  for (auto& [id, wall] : map.walls()) {
    const auto it = first_seen.find(id);
    if (it != first_seen.end()) wall = MovedWall(wall, walls->Of(it->second));
  }
}

std::optional<LoopCloser::Verified> LoopCloser::FirstVerified(
    const std::vector<Verification>& verifications, int min_hypothesis_inliers,
    const std::function<const Map&(const PlaceCandidate&)>& map_of, KeyFrameId current, const Map& map,
    std::mutex& mutex) const {
  for (const Verification& v : verifications) {
    GeometricCheckResult r =
        Verify(v.pairs, min_hypothesis_inliers, v.candidate.keyframe, map_of(v.candidate), current, map, mutex);
    if (r.accepted()) return Verified{v.candidate, std::move(r)};
  }
  return std::nullopt;
}

GeometricCheckResult LoopCloser::Verify(const std::vector<PointPair>& pairs, int min_hypothesis_inliers,
                                        KeyFrameId candidate, const Map& candidate_map, KeyFrameId current,
                                        const Map& map, std::mutex& mutex) const {
  GeometricCheckOptions check;
  check.depth_noise_at_1m = options_.depth_noise_at_1m;
  check.chi2_threshold = options_.chi2_threshold;
  check.min_inliers = min_hypothesis_inliers;
  check.seed = options_.seed;
  GeometricCheckResult hypothesis = CheckLoopGeometry(pairs, intrinsics_.fx, check);
  if (!hypothesis.accepted()) return hypothesis;
  std::vector<PointPair> guided;
  {
    std::lock_guard<std::mutex> lock(mutex);
    const KeyFrame* a = candidate_map.keyframe(candidate);
    const KeyFrame* b = map.keyframe(current);
    if (!a || !b) return GeometricCheckResult{};
    guided = GuidedPairs(*a, candidate_map, *b, hypothesis.T_b_a, intrinsics_, pyramid_, options_.guided_radius_px);
  }
  check.min_inliers = options_.min_inliers;
  return CheckLoopGeometry(guided, intrinsics_.fx, check);
}

int LoopCloser::FuseAcrossLoop(KeyFrameId kf_id, KeyFrameId candidate, Map& map) const {
  if (!map.keyframe(kf_id) || !map.keyframe(candidate)) return 0;
  std::vector<KeyFrameId> loop_side{candidate}, current_side{kf_id};
  for (KeyFrameId id : map.BestCovisible(candidate, kFuseNeighbours)) loop_side.push_back(id);
  for (KeyFrameId id : map.BestCovisible(kf_id, kFuseNeighbours)) current_side.push_back(id);
  std::vector<PointId> loop_points;
  std::set<PointId> unique;
  for (KeyFrameId id : loop_side) {
    for (PointId p : map.keyframe(id)->points) {
      if (p != kNoId && map.point(p) && unique.insert(p).second) loop_points.push_back(p);
    }
  }
  int fused = 0;
  for (KeyFrameId target : current_side) fused += FusePointsInto(target, loop_points, map, intrinsics_, pyramid_);
  for (KeyFrameId id : current_side) {
    const KeyFrame* kf = map.keyframe(id);
    if (!kf) continue;
    for (PointId p : kf->points) {
      if (p != kNoId && map.point(p)) map.UpdatePointDescription(p);
    }
  }
  for (const std::vector<KeyFrameId>* side : {&current_side, &loop_side}) {
    for (KeyFrameId id : *side) {
      if (map.keyframe(id)) map.UpdateCovisibility(id);
    }
  }
  return fused;
}

}  // namespace bimslam::slam
