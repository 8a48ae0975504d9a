#include "bim/bim_state.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace bimslam::slam {
namespace {

constexpr double kDegree = M_PI / 180.0;

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

BimState::BimState(const BimOptions& options, const bim::Model& prior, double same_surface_m)
    : options_(options), same_surface_m_(same_surface_m), faces_(FacesOf(prior)), floor_z_(FloorElevation(prior)) {
  coplanar_.resize(faces_.size());
  for (int i = 0; i < static_cast<int>(faces_.size()); ++i) {
    coplanar_[i].push_back(i);
    for (int k = 0; k < static_cast<int>(faces_.size()); ++k) {
      if (k != i && OnOnePlane(faces_[i], faces_[k])) coplanar_[i].push_back(k);
    }
  }
}

void BimState::ClearMatches() {
  matches_.clear();
  match_face_.clear();
  match_misfits_.clear();
  match_weight_score_.clear();
}

void BimState::DropMatch(size_t i) {
  matches_.erase(matches_.begin() + i);
  match_face_.erase(match_face_.begin() + i);
  match_misfits_.erase(match_misfits_.begin() + i);
  match_weight_score_.erase(match_weight_score_.begin() + i);
}

void BimState::Reset() {
  aligned_ = false;
  validated_ = false;
  carried_ = false;
  named_later_ = false;
  alignment_ = {};
  ClearMatches();
  revoked_faces_.clear();
  floor_walls_.clear();
  faces_map_.clear();
  checked_ = failed_ = 0;
  checked_planes_.clear();
}

void BimState::NewMap() {
  ended_maps_.push_back(Confirmed());
  // The new map starts where the old one ended, in its frame: a confirmed alignment carries over
  // as a prior; an older one reaches further by the drift over this map's path. A map that
  // ended before its first keyframe reached the mapper left its gap uncounted: no prior then.
  if (const std::optional<Pose> confirmed = Confirmed()) {
    prior_ = AlignmentPrior{*confirmed, 0.0};
  } else if (gap_pending_) {
    prior_.reset();
  } else if (prior_) {
    prior_->radius_m += options_.prior_drift * map_path_m_;
  }
  gap_pending_ = true;
  map_path_m_ = 0.0;
  if (aligned_ && validated_) archived_matches_.insert(archived_matches_.end(), matches_.begin(), matches_.end());
  if (!(options_.carry_over && aligned_ && validated_)) {
    Reset();
    return;
  }
  // The faces stay where the alignment put them; nothing in the new map is matched or checked
  // yet, and no pair of it is the aligned one.
  ClearMatches();
  revoked_faces_.clear();
  floor_walls_.clear();
  checked_ = failed_ = 0;
  checked_planes_.clear();
  validated_ = options_.validation_walls == 0;
  carried_ = true;
  named_later_ = false;
  ++carried_over_;
}

void BimState::Reject(const std::string& why) {
  rejected_.emplace_back(alignment_.wall_a, alignment_.wall_b);
  rejected_.emplace_back(alignment_.wall_b, alignment_.wall_a);
  char text[256];
  std::snprintf(text, sizeof(text),
                "map walls %lld/%lld on %s%+d/%s%+d, residual %.3f m: ", static_cast<long long>(alignment_.wall_a),
                static_cast<long long>(alignment_.wall_b), alignment_.bim_a.c_str(), alignment_.side_a,
                alignment_.bim_b.c_str(), alignment_.side_b, alignment_.residual);
  rejections_.push_back(text + why);
  Reset();  // keeps the rejected pairs: they are not offered again
  alignment_.reason = "rejected: " + why;
}

// A wall supports the alignment when some BIM face lies close to it (tight gates).
bool BimState::Validate(const MapWall& wall) {
  for (const BimFace& f : faces_map_) {
    if (SupportsAlignment(wall, f, options_)) return true;
  }
  return false;
}

bool BimState::AlongPlannedDirection(const MapWall& wall) const {
  for (const BimFace& f : faces_map_) {
    if (wall.plane_w.normal().dot(f.plane.normal()) >= std::cos(options_.validation_angle_deg * kDegree)) return true;
  }
  return false;
}

bool BimState::OnPlane(const MapWall& wall, const Plane& plane) const { return LiesOnPlane(wall, plane, options_); }

BimState::Standing BimState::StandingTo(const MapWall& wall, const MapWall& holder, bool seen_beside,
                                        const Plane& face) const {
  if (!OnPlane(wall, holder.plane_w)) return Standing::kApart;
  if (!seen_beside || AlongOverlap(holder, wall) <= 0.0) return Standing::kSameSurface;
  // The centre on the wall's own plane (its anchor stays where it was first seen as the plane moves).
  const Eigen::Vector3d centre = wall.Centre(Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d on_plane = centre - wall.plane_w.normal() * wall.plane_w.SignedDistance(centre);
  // Along the face's normal, out of the face.
  const double offset =
      holder.plane_w.SignedDistance(on_plane) * (holder.plane_w.normal().dot(face.normal()) >= 0.0 ? 1.0 : -1.0);
  if (std::abs(offset) <= same_surface_m_) return Standing::kSameSurface;
  return offset < 0.0 ? Standing::kBehind : Standing::kBefore;
}

bool BimState::OnNewPlane(const MapWall& wall) const {
  for (const Plane& p : checked_planes_) {
    if (OnPlane(wall, p)) return false;
  }
  return true;
}

BimState::SeenTogether BimState::SeenTogetherIn(const Map& map) const {
  SeenTogether together;
  for (const auto& [id, kf] : map.keyframes()) {
    for (const auto& [a, observation_a] : kf.walls) {
      for (const auto& [b, observation_b] : kf.walls) together[a].insert(b);
    }
  }
  return together;
}

bool BimState::SeenBeside(const SeenTogether& together, WallId a, WallId b) {
  const auto seen_with = together.find(a);
  return seen_with != together.end() && seen_with->second.count(b) > 0;
}

std::vector<bool> BimState::TakenFor(const MapWall& wall, const Map& map, const SeenTogether& together) const {
  std::vector<bool> taken(faces_map_.size(), false);
  const auto seen_beside = [&](WallId holder) { return SeenBeside(together, wall.id, holder); };
  for (size_t i = 0; i < matches_.size(); ++i) {
    if (matches_[i].wall == wall.id) continue;  // its own match (moving along its plane)
    const auto holder = map.walls().find(matches_[i].wall);
    // A piece of the same wall seen apart (across a door, or not merged yet) shares its face,
    // and so does a wall never seen beside the holder: the holder's surface seen again after
    // drift. A distinct wall does not.
    if (holder != map.walls().end() && options_.share_unseen_holder && !seen_beside(holder->first)) continue;
    if (holder == map.walls().end()) {
      for (int k : coplanar_[match_face_[i]]) taken[k] = true;
      continue;
    }
    const Standing standing =
        StandingTo(wall, holder->second, seen_beside(holder->first), faces_map_[match_face_[i]].plane);
    if (standing == Standing::kBefore || standing == Standing::kApart) {
      for (int k : coplanar_[match_face_[i]]) taken[k] = true;
    }
  }
  for (const auto& [id, face] : revoked_faces_) {
    if (id == wall.id) taken[face] = true;
  }
  return taken;
}

bool BimState::Update(const Map& map) {
  const bool was_confirmed = aligned_ && validated_;
  // Matches of walls that merged into others are dropped, freeing their faces.
  for (size_t i = 0; i < matches_.size();) {
    if (map.walls().count(matches_[i].wall)) {
      ++i;
      continue;
    }
    DropMatch(i);
  }
  const SeenTogether together = SeenTogetherIn(map);
  const auto t_relabel = std::chrono::steady_clock::now();
  Relabel(map, together, 0, false);
  timings_.relabel_ms += MsSince(t_relabel);
  ++timings_.relabel_calls;
  std::vector<MapWall> walls;
  for (const auto& [id, w] : map.walls()) walls.push_back(w);
  std::vector<Eigen::Vector3d> cameras;
  for (const auto& [id, kf] : map.keyframes()) cameras.push_back(kf.Centre());
  map_path_m_ = 0.0;
  for (size_t i = 1; i < cameras.size(); ++i) map_path_m_ += (cameras[i] - cameras[i - 1]).norm();
  if (gap_pending_ && !map.keyframes().empty()) {
    gap_pending_ = false;
    const double reach = map.keyframes().begin()->second.start_reach_m;
    if (prior_ && std::isfinite(reach)) {
      prior_->radius_m += reach;
    } else {
      prior_.reset();  // a gap without a gyro: the new map is turned by whatever the camera turned
    }
  }

  // An accepted alignment that has since put cameras inside planned walls is wrong. Only until
  // the next walls confirm it: afterwards a keyframe inside a wall is drift (a door frame passed
  // 10 cm too close), which the BIM's factors are there to correct, not a misplaced alignment.
  if (aligned_ && !validated_) {
    if (CamerasInWalls(faces_, cameras, alignment_.T_map_bim.Inverse()) >= 2) {
      Reject("it has since put keyframes inside planned walls or outside the building");
      return false;
    }
  }

  if (!aligned_) {
    const auto t0 = std::chrono::steady_clock::now();
    const bool near_prior = options_.align_near_prior && prior_;
    alignment_ = near_prior ? AlignNearPrior(walls, faces_, options_, floor_z_, *prior_, rejected_, cameras)
                            : AlignToBim(walls, faces_, options_, floor_z_, rejected_, cameras);
    timings_.align_ms += MsSince(t0);
    ++timings_.align_calls;
    if (!alignment_.accepted) return false;
    if (near_prior) ++aligned_near_prior_;
    named_later_ = !near_prior && !ended_maps_.empty();
    aligned_ = true;
    faces_map_.clear();
    for (const BimFace& f : faces_) faces_map_.push_back(Transformed(f, alignment_.T_map_bim));
    floor_map_ = Plane(Eigen::Vector3d::UnitZ(), -floor_z_).Transformed(alignment_.T_map_bim);
    checked_ = failed_ = 0;
    checked_planes_.clear();
    for (const MapWall& w : walls) {
      if (w.id == alignment_.wall_a || w.id == alignment_.wall_b) checked_planes_.push_back(w.plane_w);
    }
    validated_ = options_.validation_walls == 0;
    if (validated_) Refine(walls);
  }

  bool added = false;
  size_t first_new = matches_.size();
  for (const MapWall& w : walls) {
    if (!IsStable(w, options_)) continue;
    bool matched = false;
    for (const WallMatch& m : matches_) matched = matched || m.wall == w.id;
    if (matched) continue;
    // A wall turned away from every planned face direction says nothing about where the
    // alignment put the map (a plane fitted across a reveal, clutter): it is not evidence,
    // unless the alignment came from another map (which this one may be turned against).
    if (!validated_ && (carried_ || AlongPlannedDirection(w)) && OnNewPlane(w)) {
      checked_planes_.push_back(w.plane_w);
      ++checked_;
      if (!Validate(w)) ++failed_;
      if (checked_ >= options_.validation_walls) {
        // A prior with omitted walls leaves some true walls without a face; a wrong alignment
        // leaves nearly all of them without: reject at three quarters.
        if (4 * failed_ >= 3 * checked_) {
          Reject(std::to_string(failed_) + " of the next " + std::to_string(checked_) +
                 " walls found no BIM face under it");
          return false;
        }
        bool ambiguous = false;
        if (named_later_ && options_.unambiguous_later_maps) {
          const int own = PlacementSupport(walls, faces_, alignment_.T_map_bim, options_);
          const int other = LookAlikeSupport(walls, faces_, alignment_, options_, floor_z_, cameras);
          ambiguous = other >= own;
          if (ambiguous && checked_ >= 3 * options_.validation_walls) {
            Reject("a look-alike placement of its walls supports " + std::to_string(other) + " walls, it " +
                   std::to_string(own));
            return false;
          }
        }
        if (!ambiguous) {
          validated_ = true;
          Refine(walls);
        }
      }
    }
    const auto t0 = std::chrono::steady_clock::now();
    int face = -1;
    const std::optional<WallMatch> m = MatchWall(w, faces_map_, TakenFor(w, map, together), options_, &face);
    timings_.match_ms += MsSince(t0);
    ++timings_.match_calls;
    if (!m) continue;
    YieldTo(w, face, map, together, &first_new);
    matches_.push_back(*m);
    match_face_.push_back(face);
    match_misfits_.push_back(0);
    match_weight_score_.push_back(m->score);
    added = true;
  }
  // A new match on a plane the plan splits goes at once to the face its wall was seen on most
  // (its centroid may lie nearer another, or none: a long wall over several faces).
  if (added) {
    const auto t0 = std::chrono::steady_clock::now();
    Relabel(map, together, first_new, true);
    timings_.relabel_ms += MsSince(t0);
  }
  FindFloors(map);
  // Matches under a tentative alignment pull nothing (Targets) until it is confirmed; then all
  // of them do at once.
  return aligned_ && validated_ && (added || !was_confirmed);
}

std::map<WallId, SeenPoints> BimState::SeenPointsOf(const Map& map, const std::set<WallId>& walls) {
  // At most this many points of an observation (of up to kMaxExtentPoints): where along the
  // wall it lies, not its detail.
  constexpr size_t kPointsPerObservation = 30;
  std::map<WallId, SeenPoints> seen;
  for (const auto& [kf_id, kf] : map.keyframes()) {
    const Pose T_w_c = kf.T_c_w.Inverse();
    for (const auto& [id, o] : kf.walls) {
      if (!walls.count(id) || o.points_c.empty()) continue;
      const size_t stride = std::max<size_t>(1, o.points_c.size() / kPointsPerObservation);
      const size_t used = (o.points_c.size() + stride - 1) / stride;
      const double weight = static_cast<double>(std::max<size_t>(o.inliers, o.points_c.size())) / used;
      SeenPoints& s = seen[id];
      for (size_t k = 0; k < o.points_c.size(); k += stride) s.Add(T_w_c * o.points_c[k], weight);
    }
  }
  return seen;
}

void BimState::Relabel(const Map& map, const SeenTogether& together, size_t first, bool fresh) {
  if (!options_.relabel_coplanar) return;
  const bool by_support = options_.relabel_basis == RelabelBasis::kSupport;
  std::map<WallId, SeenPoints> seen;
  if (by_support) {
    std::set<WallId> on_shared_planes;  // only walls whose face has a neighbour on its plane
    for (size_t i = first; i < matches_.size(); ++i) {
      if (coplanar_[match_face_[i]].size() > 1) on_shared_planes.insert(matches_[i].wall);
    }
    if (on_shared_planes.empty()) return;
    seen = SeenPointsOf(map, on_shared_planes);
  }
  static const SeenPoints kUnseen;
  for (size_t i = first; i < matches_.size(); ++i) {
    if (coplanar_[match_face_[i]].size() < 2) continue;
    const MapWall& wall = map.walls().at(matches_[i].wall);
    const auto it = seen.find(wall.id);
    const SeenPoints& points = it == seen.end() ? kUnseen : it->second;
    const auto measure = [&](int k) {
      return by_support ? SupportOn(points, faces_map_[k]) : CoveredLength(wall, faces_map_[k]);
    };
    const std::vector<bool> taken = TakenFor(wall, map, together);
    int best = match_face_[i];
    std::optional<WallMatch> moved;
    // A match held so far moves by a margin only; a new one has no face to keep.
    const double margin = fresh        ? 0.0
                          : by_support ? options_.relabel_margin_share * points.total
                                       : options_.relabel_margin_m;
    double covered = measure(best) + margin;
    for (int k : coplanar_[match_face_[i]]) {
      if (k == match_face_[i] || taken[k]) continue;
      const double c = measure(k);
      if (!(c > covered)) continue;
      const WallMatch m = ScoreMatch(wall, faces_map_[k], options_);
      if (m.d_lat > options_.tau_c) continue;  // within the gates
      covered = c;
      best = k;
      moved = m;
    }
    if (!moved) continue;
    matches_[i] = *moved;
    match_face_[i] = best;
    ++relabelled_;
  }
}

void BimState::YieldTo(const MapWall& wall, int face, const Map& map, const SeenTogether& together, size_t* first_new) {
  const std::vector<int>& line = coplanar_[face];
  for (size_t i = 0; i < matches_.size();) {
    const auto holder = map.walls().find(matches_[i].wall);
    const bool in_line = std::find(line.begin(), line.end(), match_face_[i]) != line.end();
    const bool beside = holder != map.walls().end() && SeenBeside(together, wall.id, holder->first);
    if (!in_line || !beside || StandingTo(wall, holder->second, true, faces_map_[face].plane) != Standing::kBehind) {
      ++i;
      continue;
    }
    DropMatch(i);
    if (i < *first_new) --*first_new;
    ++yielded_;
  }
}

void BimState::Refine(const std::vector<MapWall>& walls) {
  if (!options_.refine) return;
  const std::optional<Pose> refined = RefineAlignment(walls, faces_, alignment_.T_map_bim, options_);
  if (!refined) return;
  alignment_.T_map_bim = *refined;
  for (size_t i = 0; i < faces_.size(); ++i) faces_map_[i] = Transformed(faces_[i], *refined);
  floor_map_ = Plane(Eigen::Vector3d::UnitZ(), -floor_z_).Transformed(*refined);
  ++refined_;
}

void BimState::FindFloors(const Map& map) {
  floor_walls_.clear();
  if (!options_.floor || !aligned_ || !validated_) return;
  for (const auto& [id, w] : map.walls()) {
    if (!w.floor || w.observations < options_.min_observations) continue;
    const double angle = AngleBetween(w.plane_w.normal(), floor_map_.normal());
    // The height of the map's floor over the planned one, at a point of the floor's plane.
    const Eigen::Vector3d on_plane = w.anchor_w - w.plane_w.normal() * w.plane_w.SignedDistance(w.anchor_w);
    if (angle <= options_.validation_angle_deg * kDegree &&
        std::abs(floor_map_.SignedDistance(on_plane)) <= options_.validation_offset_m) {
      floor_walls_.push_back(id);
    }
  }
}

double BimState::SqrtInformation(double score) const {
  return 1.0 / std::sqrt(options_.beta * std::max(score, options_.score_floor));
}

std::map<WallId, std::pair<Plane, double>> BimState::Targets() const {
  std::map<WallId, std::pair<Plane, double>> out;
  if (!aligned_ || !validated_) return out;  // nothing pulls the map before the alignment is confirmed
  for (size_t i = 0; i < matches_.size(); ++i) {
    out.emplace(matches_[i].wall,
                std::make_pair(faces_map_[match_face_[i]].plane, SqrtInformation(match_weight_score_[i])));
  }
  // The floor at the best score's covariance: the planned level is no guess.
  for (WallId id : floor_walls_) out.emplace(id, std::make_pair(floor_map_, SqrtInformation(options_.score_floor)));
  return out;
}

int BimState::CheckMatches(const Map& map) {
  if (!aligned_ || !validated_ || options_.revoke_after == 0) return 0;
  int revoked = 0;
  for (size_t i = 0; i < matches_.size();) {
    const auto wall = map.walls().find(matches_[i].wall);
    if (wall == map.walls().end()) {
      ++i;
      continue;
    }
    const double angle_deg =
        AngleBetween(wall->second.plane_w.normal(), faces_map_[match_face_[i]].plane.normal()) / kDegree;
    match_misfits_[i] = angle_deg > options_.revoke_angle_deg ? match_misfits_[i] + 1 : 0;
    if (match_misfits_[i] < options_.revoke_after) {
      ++i;
      continue;
    }
    revoked_.emplace_back(matches_[i], angle_deg);
    // Not offered again, nor the faces in line with it (the same plane, the same misfit).
    for (int k : coplanar_[match_face_[i]]) revoked_faces_.emplace_back(matches_[i].wall, k);
    DropMatch(i);
    ++revoked;
  }
  return revoked;
}

}  // namespace bimslam::slam
