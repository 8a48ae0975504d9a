#include "local_mapper.h"

#include <Eigen/SVD>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>

#include "backend/optimizer.h"
#include "frontend/matcher.h"

namespace bimslam::slam {
namespace {

double MillisecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

Eigen::Vector3d NormalisedRay(const Keypoint& k, const PinholeIntrinsics& in) {
  return Eigen::Vector3d((k.uv_undistorted.x() - in.cx) / in.fx, (k.uv_undistorted.y() - in.cy) / in.fy, 1.0);
}

// Linear triangulation (DLT) from two views' normalised rays.
bool TriangulateLinear(const Eigen::Vector3d& x1, const Pose& T1, const Eigen::Vector3d& x2, const Pose& T2,
                       Eigen::Vector3d* p_w) {
  Eigen::Matrix<double, 3, 4> P1, P2;
  P1 << T1.rotation(), T1.translation();
  P2 << T2.rotation(), T2.translation();
  Eigen::Matrix4d A;
  A.row(0) = x1.x() * P1.row(2) - P1.row(0);
  A.row(1) = x1.y() * P1.row(2) - P1.row(1);
  A.row(2) = x2.x() * P2.row(2) - P2.row(0);
  A.row(3) = x2.y() * P2.row(2) - P2.row(1);
  const Eigen::JacobiSVD<Eigen::Matrix4d> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (std::abs(h.w()) < 1e-12) return false;
  *p_w = h.head<3>() / h.w();
  return p_w->allFinite();
}

// Whitened squared reprojection error of a world point in a keyframe's keypoint.
double ReprojectionChi2(const Eigen::Vector3d& p_w, const KeyFrame& kf, int feature, const PinholeIntrinsics& in,
                        const ScalePyramid& pyramid, bool* in_front) {
  const Eigen::Vector3d p_c = kf.T_c_w * p_w;
  *in_front = p_c.z() > 0.0;
  if (!*in_front) return std::numeric_limits<double>::infinity();
  const Keypoint& k = kf.features.keypoints[feature];
  const double u = in.fx * p_c.x() / p_c.z() + in.cx, v = in.fy * p_c.y() / p_c.z() + in.cy;
  double e2 =
      (u - k.uv_undistorted.x()) * (u - k.uv_undistorted.x()) + (v - k.uv_undistorted.y()) * (v - k.uv_undistorted.y());
  if (k.has_depth()) {
    const double ur = u - in.baseline_fx / p_c.z();
    e2 += (ur - k.u_right) * (ur - k.u_right);
  }
  return e2 * pyramid.inv_sigma2[k.octave];
}

}  // namespace

LocalMapper::LocalMapper(const MappingOptions& options, const WallsOptions& walls, const PinholeIntrinsics& intrinsics,
                         const ScalePyramid& pyramid, double close_depth_m, int solver_threads)
    : options_(options),
      walls_(walls),
      intrinsics_(intrinsics),
      pyramid_(pyramid),
      close_depth_m_(close_depth_m),
      solver_threads_(solver_threads) {}

MappingStats LocalMapper::Process(KeyFrameId kf_id, Map& map, std::mutex& mutex) {
  const auto t0 = std::chrono::steady_clock::now();
  MappingStats stats;
  {
    std::lock_guard<std::mutex> lock(mutex);
    const KeyFrame* kf = map.keyframe(kf_id);
    if (!kf) return stats;
    // Points the tracker made from this keyframe's depth are watched like triangulated ones.
    for (PointId id : kf->points) {
      const MapPoint* p = id == kNoId ? nullptr : map.point(id);
      if (p && p->first_keyframe == kf_id) recent_points_.push_back(id);
    }
    CullRecentPoints(kf_id, map, &stats);
    Triangulate(kf_id, map, &stats);
    Fuse(kf_id, map);
    if (bim_) stats.new_bim_matches = bim_->Update(map);
  }
  stats.local_ba_ms = LocalBundleAdjustment(kf_id, map, mutex, &stats);
  ++keyframes_processed_;
  // The structural optimisation runs periodically, and at once when the BIM newly holds walls
  // (new matches under a confirmed alignment, or its confirmation).
  if (walls_.enabled && (stats.new_bim_matches || keyframes_processed_ % walls_.structural_every_keyframes == 0)) {
    stats.structure_ms = StructuralOptimisation(map, mutex);
    stats.structure_ran = true;
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (options_.cull_keyframes && map.keyframe(kf_id)) CullKeyFrames(kf_id, map, &stats);
  }
  stats.total_ms = MillisecondsSince(t0);
  return stats;
}

void LocalMapper::CullRecentPoints(KeyFrameId kf_id, Map& map, MappingStats* stats) {
  std::vector<PointId> kept;
  for (PointId id : recent_points_) {
    const MapPoint* p = map.point(id);
    if (!p) continue;
    const KeyFrameId age = kf_id - p->first_keyframe;
    if (p->FoundRatio() < 0.25 || (age >= 2 && map.ObservationWeight(*p) <= 3)) {
      map.ErasePoint(id);
      ++stats->points_culled;
    } else if (age < 3) {
      kept.push_back(id);
    }
  }
  recent_points_ = std::move(kept);
}

void LocalMapper::Triangulate(KeyFrameId kf_id, Map& map, MappingStats* stats) {
  const double baseline = intrinsics_.baseline_fx / intrinsics_.fx;
  const double ratio_factor = 1.5 * pyramid_.scale_factor;
  for (KeyFrameId other_id : map.BestCovisible(kf_id, options_.triangulation_neighbours)) {
    const KeyFrame& kf1 = *map.keyframe(kf_id);
    const KeyFrame& kf2 = *map.keyframe(other_id);
    const Eigen::Vector3d o1 = kf1.Centre(), o2 = kf2.Centre();
    // With depth, a baseline shorter than the virtual stereo one adds nothing.
    if ((o2 - o1).norm() < baseline) continue;
    const Eigen::Matrix3d R1_wc = kf1.T_c_w.rotation().transpose(), R2_wc = kf2.T_c_w.rotation().transpose();
    for (const EpipolarPair& pair : SearchForTriangulation(kf1, kf2, intrinsics_, pyramid_)) {
      if (kf1.points[pair.index1] != kNoId || kf2.points[pair.index2] != kNoId) continue;
      const Keypoint& k1 = kf1.features.keypoints[pair.index1];
      const Keypoint& k2 = kf2.features.keypoints[pair.index2];
      const Eigen::Vector3d x1 = NormalisedRay(k1, intrinsics_), x2 = NormalisedRay(k2, intrinsics_);
      const Eigen::Vector3d ray1 = R1_wc * x1, ray2 = R2_wc * x2;
      const double cos_rays = ray1.dot(ray2) / (ray1.norm() * ray2.norm());
      const double cos_stereo1 = k1.has_depth() ? std::cos(2.0 * std::atan2(baseline / 2.0, k1.depth)) : 2.0;
      const double cos_stereo2 = k2.has_depth() ? std::cos(2.0 * std::atan2(baseline / 2.0, k2.depth)) : 2.0;
      const double cos_stereo = std::min(cos_stereo1, cos_stereo2);
      Eigen::Vector3d p_w;
      if (cos_rays < cos_stereo && cos_rays > 0.0 && (k1.has_depth() || k2.has_depth() || cos_rays < 0.9998)) {
        if (!TriangulateLinear(x1, kf1.T_c_w, x2, kf2.T_c_w, &p_w)) continue;
      } else if (k1.has_depth() && cos_stereo1 < cos_stereo2) {
        p_w = kf1.T_c_w.Inverse() * (x1 * k1.depth);
      } else if (k2.has_depth() && cos_stereo2 < cos_stereo1) {
        p_w = kf2.T_c_w.Inverse() * (x2 * k2.depth);
      } else {
        continue;  // too little parallax and no depth
      }
      bool front1 = false, front2 = false;
      const double chi1 = ReprojectionChi2(p_w, kf1, pair.index1, intrinsics_, pyramid_, &front1);
      const double chi2 = ReprojectionChi2(p_w, kf2, pair.index2, intrinsics_, pyramid_, &front2);
      if (!front1 || !front2) continue;
      if (chi1 > (k1.has_depth() ? kChi2Stereo : kChi2Mono) || chi2 > (k2.has_depth() ? kChi2Stereo : kChi2Mono))
        continue;
      // The two keypoints' scales must agree with the two distances.
      const double d1 = (p_w - o1).norm(), d2 = (p_w - o2).norm();
      if (d1 <= 0.0 || d2 <= 0.0) continue;
      const double ratio_distance = d2 / d1;
      const double ratio_octave = pyramid_.scale[k1.octave] / pyramid_.scale[k2.octave];
      if (ratio_distance * ratio_factor < ratio_octave || ratio_distance > ratio_octave * ratio_factor) continue;
      const PointId id = map.AddPoint(p_w, kf_id, pair.index1);
      map.AddObservation(id, other_id, pair.index2);
      map.UpdatePointDescription(id);
      recent_points_.push_back(id);
      ++stats->points_created;
    }
  }
}

int LocalMapper::FuseInto(KeyFrameId target_id, const std::vector<PointId>& points, Map& map) const {
  return FusePointsInto(target_id, points, map, intrinsics_, pyramid_);
}

int FusePointsInto(KeyFrameId target_id, const std::vector<PointId>& points, Map& map,
                   const PinholeIntrinsics& intrinsics, const ScalePyramid& pyramid) {
  int fused = 0;
  for (PointId id : points) {
    const KeyFrame* target = map.keyframe(target_id);
    const MapPoint* p = map.point(id);
    if (!target || !p || p->observations.count(target_id)) continue;
    const Eigen::Vector3d p_c = target->T_c_w * p->p_w;
    Eigen::Vector2d uv;
    if (!ProjectToPixel(p_c, intrinsics, &uv)) continue;
    const Eigen::Vector3d ray = p->p_w - target->Centre();
    const double distance = ray.norm();
    if (distance < p->min_distance || distance > p->max_distance) continue;
    if (ray.dot(p->view_direction_w) < 0.5 * distance) continue;
    const int level = p->PredictLevel(distance, pyramid);
    const double radius = 3.0 * pyramid.scale[level];
    const double ur = uv.x() - intrinsics.baseline_fx / p_c.z();
    int best = 256, best_index = -1;
    for (int i : target->features.grid.InArea(target->features.keypoints, uv.x(), uv.y(), radius,
                                              std::max(0, level - 1), level)) {
      const Keypoint& k = target->features.keypoints[i];
      double e2 = (k.uv_undistorted - uv).squaredNorm();
      if (k.has_depth()) e2 += (k.u_right - ur) * (k.u_right - ur);
      if (e2 * pyramid.inv_sigma2[k.octave] > (k.has_depth() ? kChi2Stereo : kChi2Mono)) continue;
      const int d = HammingDistance(p->descriptor, target->features.descriptors[i]);
      if (d < best) {
        best = d;
        best_index = i;
      }
    }
    if (best_index < 0 || best > kDescriptorLow) continue;
    const PointId existing = target->points[best_index];
    if (existing != kNoId && map.point(existing)) {
      // Two points for one keypoint are one point: keep the better observed.
      if (map.point(existing)->observations.size() > p->observations.size()) {
        map.ReplacePoint(id, existing);
      } else {
        map.ReplacePoint(existing, id);
      }
    } else {
      map.AddObservation(id, target_id, best_index);
    }
    ++fused;
  }
  return fused;
}

void LocalMapper::Fuse(KeyFrameId kf_id, Map& map) {
  std::vector<KeyFrameId> targets = map.BestCovisible(kf_id, options_.triangulation_neighbours);
  std::set<KeyFrameId> seen(targets.begin(), targets.end());
  seen.insert(kf_id);
  const size_t direct = targets.size();
  for (size_t i = 0; i < direct; ++i) {
    for (KeyFrameId second : map.BestCovisible(targets[i], 5)) {
      if (seen.insert(second).second) targets.push_back(second);
    }
  }
  // This keyframe's points into its neighbours, then the neighbours' points into it.
  for (KeyFrameId target : targets) {
    const std::vector<PointId> own = map.keyframe(kf_id)->points;
    FuseInto(target, own, map);
  }
  std::vector<PointId> theirs;
  std::set<PointId> unique;
  for (KeyFrameId target : targets) {
    const KeyFrame* t = map.keyframe(target);
    if (!t) continue;
    for (PointId id : t->points) {
      if (id != kNoId && unique.insert(id).second) theirs.push_back(id);
    }
  }
  FuseInto(kf_id, theirs, map);
  for (PointId id : map.keyframe(kf_id)->points) {
    if (id != kNoId && map.point(id)) map.UpdatePointDescription(id);
  }
  map.UpdateCovisibility(kf_id);
}

double LocalMapper::LocalBundleAdjustment(KeyFrameId kf_id, Map& map, std::mutex& mutex, MappingStats* stats) {
  BundleProblem problem;
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (!map.keyframe(kf_id)) return 0.0;
    std::vector<KeyFrameId> window{kf_id};
    for (KeyFrameId id : map.BestCovisible(kf_id, options_.local_ba_window)) window.push_back(id);
    std::set<KeyFrameId> free_set(window.begin(), window.end());
    std::set<PointId> points;
    for (KeyFrameId id : window) {
      for (PointId p : map.keyframe(id)->points) {
        if (p != kNoId && map.point(p)) points.insert(p);
      }
    }
    // Keyframes outside the window that see its points hold the gauge; the most involved first.
    std::map<KeyFrameId, int> outside;
    for (PointId p : points) {
      for (const auto& [kf, feature] : map.point(p)->observations) {
        if (!free_set.count(kf)) ++outside[kf];
      }
    }
    std::vector<std::pair<int, KeyFrameId>> ranked;
    for (const auto& [kf, n] : outside) ranked.emplace_back(-n, kf);
    std::sort(ranked.begin(), ranked.end());
    if (static_cast<int>(ranked.size()) > options_.local_ba_max_fixed) ranked.resize(options_.local_ba_max_fixed);
    for (KeyFrameId id : window) {
      const KeyFrame& kf = *map.keyframe(id);
      problem.T_c_w[id] = kf.T_c_w;
      if (kf.level_up) problem.level_ups[id] = *kf.level_up;
    }
    for (const auto& [n, id] : ranked) {
      problem.T_c_w[id] = map.keyframe(id)->T_c_w;
      problem.fixed.insert(id);
    }
    // The map's first keyframe anchors the world frame.
    const KeyFrameId first = map.keyframes().begin()->first;
    if (problem.T_c_w.count(first)) problem.fixed.insert(first);
    // A keyframe started after dead reckoning shares no points with the map yet: it holds its
    // own gauge (the odometry placed it; the walls and the structural optimisation correct it).
    if (problem.fixed.empty()) problem.fixed.insert(kf_id);
    for (PointId p : points) {
      const MapPoint& mp = *map.point(p);
      problem.p_w[p] = mp.p_w;
      for (const auto& [kf, feature] : mp.observations) {
        if (!problem.T_c_w.count(kf)) continue;
        problem.observations.push_back({kf, p, Measurement::Of(map.keyframe(kf)->features.keypoints[feature])});
      }
    }
    // The walls the window sees, with every observation of them by the problem's keyframes.
    for (KeyFrameId id : window) {
      for (const auto& [wall, observation] : map.keyframe(id)->walls) {
        if (map.walls().count(wall)) problem.walls.emplace(wall, map.walls().at(wall).plane_w);
      }
    }
    for (const auto& [id, T] : problem.T_c_w) {
      for (const auto& [wall, observation] : map.keyframe(id)->walls) {
        if (problem.walls.count(wall)) problem.wall_observations.push_back({id, wall, observation});
      }
    }
    // Optionally, the window's points that lie on a wall (near its plane, inside its seen
    // extent) are held on it.
    if (walls_.point_on_wall) {
      for (const auto& [wall_id, plane] : problem.walls) {
        const MapWall& w = map.walls().at(wall_id);
        if (w.floor) continue;
        const Eigen::Vector3d along = AlongWall(w.plane_w, Eigen::Vector3d::UnitZ());
        for (const auto& [point_id, p] : problem.p_w) {
          if (std::abs(w.plane_w.SignedDistance(p)) > walls_.point_on_wall_band_m) continue;
          const double s = along.dot(p - w.anchor_w);
          if (s < w.along_min || s > w.along_max || p.z() < w.z_min || p.z() > w.z_max) continue;
          problem.points_on_walls.push_back({point_id, wall_id, walls_.point_on_wall_sigma_m});
        }
      }
    }
    if (bim_) problem.bim_targets = bim_->TargetsFor(problem.walls);
  }
  const auto t0 = std::chrono::steady_clock::now();
  BundleSettings settings;
  settings.robust_iterations = options_.local_ba_iterations;
  settings.refine_iterations = options_.local_ba_refine_iterations;
  settings.threads = solver_threads_;
  settings.wall_sigma_scale = walls_.wall_sigma_scale;
  settings.wall_huber = walls_.huber_width;
  if (bim_) settings.bim_huber = bim_->options().huber_width;
  const BundleResult result = SolveBundle(problem, intrinsics_, pyramid_, settings);
  const double ms = MillisecondsSince(t0);
  // A refused solution leaves the map as it was, its outlier flags too.
  stats->local_ba_refused = result.refused;
  if (!result.usable) return ms;

  std::lock_guard<std::mutex> lock(mutex);
  for (size_t i = 0; i < problem.observations.size(); ++i) {
    if (!result.outlier[i]) continue;
    const auto& o = problem.observations[i];
    const MapPoint* p = map.point(o.point);
    if (p && p->observations.count(o.keyframe)) map.EraseObservation(o.point, o.keyframe);
  }
  for (const auto& [id, T] : result.T_c_w) {
    if (KeyFrame* kf = map.keyframe(id)) kf->T_c_w = T;
  }
  for (const auto& [id, p_w] : result.p_w) {
    if (MapPoint* p = map.point(id)) {
      p->p_w = p_w;
      map.UpdatePointDescription(id);
    }
  }
  for (const auto& [id, plane] : result.walls) {
    const auto it = map.walls().find(id);
    if (it != map.walls().end()) it->second.plane_w = plane;
  }
  // Matches the optimisation could not reconcile with the rest of the map are revoked.
  if (bim_) bim_->CheckMatches(map);
  return ms;
}

Pose LinkMeasurement(const KeyFrame& kf_i, const KeyFrame& kf_j) {
  if (kf_j.gap_link && kf_j.gap_link->first == kf_i.id) return kf_j.gap_link->second.Inverse();
  return kf_i.T_c_w * kf_j.T_c_w.Inverse();
}

std::vector<StructureProblem::Edge> StructureEdges(const Map& map, const PinholeIntrinsics& intrinsics,
                                                   const ScalePyramid& pyramid) {
  // Each keyframe to its best covisible ones, to its parent and to the keyframe before it, each
  // pair once; the prior's sigmas, grown across a dead-reckoned gap, per pair. The link to the
  // keyframe before (the tracking went from one to the other) keeps the graph connected: best
  // covisible neighbours alone can split it into groups, and culled keyframes' children can
  // adopt each other, leaving a group with no factor to the rest, free to slide along its walls.
  struct Sigmas {
    double t, r;
  };
  std::map<std::pair<KeyFrameId, KeyFrameId>, Sigmas> pairs;  // -> the prior's sigmas
  const Sigmas tracked{kStructurePriorSigmaT, kStructurePriorSigmaR};
  KeyFrameId previous = kNoId;
  for (const auto& [id, kf] : map.keyframes()) {
    for (KeyFrameId other : map.BestCovisible(id, 3)) pairs.emplace(std::minmax(id, other), tracked);
    // Across a dead-reckoned gap the link is the odometry's: its error grows like a random walk
    // over the frames (a few millimetres and ~0.1 degree per frame on the D435i). Across a
    // gyro-propagated one the rotation is the gyro's (good to the prior's 0.5 degree over
    // seconds) and the translation is known to a change of walking speed over the gap.
    // A loss after dead-reckoned frames adds both (in quadrature).
    const double gap = std::sqrt(static_cast<double>(std::max(kf.dead_reckoned_frames, 1)));
    Sigmas link{kStructurePriorSigmaT * gap, kStructurePriorSigmaR * gap};
    if (kf.propagated_sigma_m > 0.0) {
      const double dr = std::sqrt(static_cast<double>(kf.dead_reckoned_frames));
      link = {std::max(std::hypot(kf.propagated_sigma_m, kStructurePriorSigmaT * dr), kStructurePriorSigmaT),
              std::hypot(kStructurePriorSigmaR, kStructurePriorSigmaR * dr)};
    }
    if (kf.parent != kNoId && map.keyframe(kf.parent)) pairs[std::minmax(id, kf.parent)] = link;
    if (previous != kNoId) pairs.emplace(std::minmax(previous, id), link);
    previous = id;
  }
  // The points each pair shares (point, feature in i, feature in j), and in how many pairs each
  // of a keyframe's measurements takes part.
  struct Shared {
    PointId point;
    int feature_i, feature_j;
  };
  std::map<std::pair<KeyFrameId, KeyFrameId>, std::vector<Shared>> shared;
  std::map<std::pair<PointId, KeyFrameId>, int> uses;
  for (const auto& [pair, sigmas] : pairs) {
    const KeyFrame& kf_i = *map.keyframe(pair.first);
    std::vector<Shared>& list = shared[pair];
    for (int f = 0; f < static_cast<int>(kf_i.points.size()); ++f) {
      const PointId id = kf_i.points[f];
      const MapPoint* p = id == kNoId ? nullptr : map.point(id);
      if (!p) continue;
      const auto in_j = p->observations.find(pair.second);
      if (in_j == p->observations.end()) continue;
      list.push_back({id, f, in_j->second});
      ++uses[{id, pair.first}];
      ++uses[{id, pair.second}];
    }
  }
  std::vector<StructureProblem::Edge> edges;
  for (const auto& [pair, sigmas] : pairs) {
    const KeyFrame& kf_i = *map.keyframe(pair.first);
    const KeyFrame& kf_j = *map.keyframe(pair.second);
    std::vector<SharedPoint> points;
    for (const Shared& s : shared.at(pair)) {
      points.push_back({map.point(s.point)->p_w, Measurement::Of(kf_i.features.keypoints[s.feature_i]),
                        Measurement::Of(kf_j.features.keypoints[s.feature_j]), 1.0 / uses.at({s.point, pair.first}),
                        1.0 / uses.at({s.point, pair.second})});
    }
    Eigen::Matrix<double, 6, 6> information =
        RelativePoseInformation(kf_i.T_c_w, kf_j.T_c_w, points, intrinsics, pyramid);
    const double sigma_t = sigmas.t, sigma_r = sigmas.r;
    information.diagonal() +=
        Eigen::Matrix<double, 6, 1>(1 / (sigma_t * sigma_t), 1 / (sigma_t * sigma_t), 1 / (sigma_t * sigma_t),
                                    1 / (sigma_r * sigma_r), 1 / (sigma_r * sigma_r), 1 / (sigma_r * sigma_r));
    edges.push_back({pair.first, pair.second, LinkMeasurement(kf_i, kf_j), information});
  }
  return edges;
}

double LocalMapper::StructuralOptimisation(Map& map, std::mutex& mutex) {
  StructureProblem problem;
  std::map<KeyFrameId, Pose> before;
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (map.walls().empty() || map.keyframes().size() < 3) return 0.0;
    for (const auto& [id, kf] : map.keyframes()) {
      problem.T_c_w[id] = kf.T_c_w;
      if (kf.level_up) problem.level_ups[id] = *kf.level_up;
    }
    problem.fixed = map.keyframes().begin()->first;
    problem.edges = StructureEdges(map, intrinsics_, pyramid_);
    for (const auto& [id, kf] : map.keyframes()) {
      for (const auto& [wall, observation] : kf.walls) {
        if (!map.walls().count(wall)) continue;
        problem.walls.emplace(wall, map.walls().at(wall).plane_w);
        problem.wall_observations.push_back({id, wall, observation});
      }
    }
    if (bim_) problem.bim_targets = bim_->TargetsFor(problem.walls);
    before = problem.T_c_w;
  }
  const auto t0 = std::chrono::steady_clock::now();
  BundleSettings settings;
  settings.threads = solver_threads_;
  settings.wall_sigma_scale = walls_.wall_sigma_scale;
  settings.wall_huber = walls_.huber_width;
  if (bim_) settings.bim_huber = bim_->options().huber_width;
  const StructureResult result = SolveStructure(problem, settings, 10);
  const double ms = MillisecondsSince(t0);
  if (!result.usable) return ms;

  std::lock_guard<std::mutex> lock(mutex);
  // Points move with their reference keyframe's correction.
  std::map<KeyFrameId, Pose> correction;  // T_w_new * T_old_w... as a map of points
  for (const auto& [id, T_new] : result.T_c_w) {
    KeyFrame* kf = map.keyframe(id);
    if (!kf) continue;
    correction[id] = T_new.Inverse() * before.at(id);
    kf->T_c_w = T_new;
  }
  for (const auto& [id, p] : map.points()) {
    const auto it = correction.find(p.reference_keyframe);
    if (it != correction.end()) map.point(id)->p_w = it->second * p.p_w;
  }
  for (const auto& [id, plane] : result.walls) {
    const auto it = map.walls().find(id);
    if (it != map.walls().end()) it->second.plane_w = plane;
  }
  // Matches the optimisation could not reconcile with the rest of the map are revoked.
  if (bim_) bim_->CheckMatches(map);
  return ms;
}

void LocalMapper::CullKeyFrames(KeyFrameId kf_id, Map& map, MappingStats* stats) {
  const KeyFrameId first = map.keyframes().begin()->first;
  for (KeyFrameId id : map.BestCovisible(kf_id, 1 << 20)) {
    const KeyFrame* kf = map.keyframe(id);
    if (!kf || id == first || id == kf_id) continue;
    int total = 0, redundant = 0;
    for (int i = 0; i < static_cast<int>(kf->points.size()); ++i) {
      const PointId pid = kf->points[i];
      const MapPoint* p = pid == kNoId ? nullptr : map.point(pid);
      if (!p) continue;
      const Keypoint& k = kf->features.keypoints[i];
      // Only points with close depth count (as ORB-SLAM does for RGB-D).
      if (!k.has_depth() || k.depth > close_depth_m_) continue;
      ++total;
      if (map.ObservationWeight(*p) <= 3) continue;
      int others = 0;
      for (const auto& [other, feature] : p->observations) {
        if (other == id) continue;
        if (map.keyframe(other)->features.keypoints[feature].octave <= k.octave + 1) ++others;
        if (others >= 3) break;
      }
      if (others >= 3) ++redundant;
    }
    if (total > 0 && redundant > options_.keyframe_redundancy * total) {
      map.EraseKeyFrame(id);
      ++stats->keyframes_culled;
    }
  }
}

}  // namespace bimslam::slam
