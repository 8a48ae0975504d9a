#include "walls/wall_mapper.h"

#include <algorithm>
#include <cmath>

namespace bimslam::slam {
namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;

struct Interval {
  double lo = 1e18, hi = -1e18;
};

// The observation in the world: its plane, and its extent along the wall's direction from
// `anchor` and in height.
struct WorldObservation {
  Plane plane_w{Eigen::Vector3d::UnitX(), 0.0};
  Eigen::Vector3d centroid_w;
  std::vector<Eigen::Vector3d> points_w;
};

WorldObservation ToWorld(const PlaneObservation& o, const Pose& T_c_w) {
  const Pose T_w_c = T_c_w.Inverse();
  WorldObservation w;
  w.plane_w = o.plane_c.Transformed(T_w_c);
  w.centroid_w = T_w_c * o.centroid_c;
  w.points_w.reserve(o.points_c.size());
  for (const auto& p : o.points_c) w.points_w.push_back(T_w_c * p);
  return w;
}

Interval Along(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& anchor,
               const Eigen::Vector3d& along) {
  Interval i;
  for (const auto& p : points) {
    const double s = along.dot(p - anchor);
    i.lo = std::min(i.lo, s);
    i.hi = std::max(i.hi, s);
  }
  return i;
}

bool SameWall(const MapWall& wall, const Plane& plane, const Eigen::Vector3d& centroid, const Interval& along,
              const WallsOptions& o, double* score) {
  const double cos_angle = wall.plane_w.normal().dot(plane.normal());
  if (cos_angle < std::cos(o.associate_angle_deg * kDegree)) return false;  // anti-parallel faces never pass
  const double offset = std::abs(wall.plane_w.SignedDistance(centroid));
  if (offset > o.associate_distance_m) return false;
  if (!wall.floor) {
    const double gap = std::max({0.0, along.lo - wall.along_max, wall.along_min - along.hi});
    if (gap > o.associate_gap_m) return false;
  }
  *score = offset / o.associate_distance_m + (1.0 - cos_angle);
  return true;
}

void Extend(MapWall* wall, const std::vector<Eigen::Vector3d>& points_w, const Eigen::Vector3d& up_w) {
  const Interval a = Along(points_w, wall->anchor_w, AlongWall(wall->plane_w, up_w));
  wall->along_min = std::min(wall->along_min, a.lo);
  wall->along_max = std::max(wall->along_max, a.hi);
  for (const auto& p : points_w) {
    wall->z_min = std::min(wall->z_min, up_w.dot(p));
    wall->z_max = std::max(wall->z_max, up_w.dot(p));
  }
}

}  // namespace

WallId AssociateWall(const Map& map, const PlaneObservation& observation, const Pose& T_c_w,
                     const WallsOptions& options, const Eigen::Vector3d& up_w) {
  const WorldObservation w = ToWorld(observation, T_c_w);
  WallId best = kNoId;
  double best_score = 1e18;
  for (const auto& [id, wall] : map.walls()) {
    if (wall.floor != observation.floor) continue;
    const Interval along = Along(w.points_w, wall.anchor_w, AlongWall(wall.plane_w, up_w));
    double score;
    if (SameWall(wall, w.plane_w, w.centroid_w, along, options, &score) && score < best_score) {
      best_score = score;
      best = id;
    }
  }
  return best;
}

int InsertWallObservations(Map& map, KeyFrameId kf_id, const std::vector<PlaneObservation>& observations,
                           const WallsOptions& options, const Eigen::Vector3d& up_w) {
  KeyFrame* kf = map.keyframe(kf_id);
  if (!kf) return 0;
  std::vector<WallId> touched;
  for (const PlaneObservation& o : observations) {
    WallId id = AssociateWall(map, o, kf->T_c_w, options, up_w);
    const WorldObservation w = ToWorld(o, kf->T_c_w);
    if (id == kNoId) {
      id = map.NextWallId();
      MapWall& wall = map.walls()[id];
      wall.id = id;
      wall.plane_w = w.plane_w;
      wall.floor = o.floor;
      wall.anchor_w = w.centroid_w;
      wall.along_min = wall.along_max = 0.0;
      wall.z_min = wall.z_max = up_w.dot(w.centroid_w);
    }
    MapWall& wall = map.walls().at(id);
    Extend(&wall, w.points_w, up_w);
    ++wall.observations;
    for (const auto& [key, n] : o.votes) wall.votes[key] += n;
    kf->walls.emplace_back(id, o);
    touched.push_back(id);
  }

  // Walls that now overlap another one are the same wall: the less observed joins the other.
  int merges = 0;
  for (WallId id : touched) {
    auto it = map.walls().find(id);
    if (it == map.walls().end()) continue;
    MapWall& a = it->second;
    for (auto& [other_id, b] : map.walls()) {
      if (other_id == id || b.floor != a.floor) continue;
      const auto [a_lo, a_hi] = a.SegmentEnds(up_w);
      const Interval span = Along({a_lo, a_hi}, b.anchor_w, AlongWall(b.plane_w, up_w));
      double score;
      if (!SameWall(b, a.plane_w, a.Centre(up_w), span, options, &score)) continue;
      MapWall& keep = a.observations >= b.observations ? a : b;
      MapWall& gone = &keep == &a ? b : a;
      const auto [gone_lo, gone_hi] = gone.SegmentEnds(up_w);
      Extend(&keep, {gone_lo, gone_hi}, up_w);
      keep.z_min = std::min(keep.z_min, gone.z_min);
      keep.z_max = std::max(keep.z_max, gone.z_max);
      keep.observations += gone.observations;
      for (const auto& [key, n] : gone.votes) keep.votes[key] += n;
      const WallId from = gone.id, to = keep.id;
      std::vector<KeyFrameId> ids;
      for (const auto& entry : map.keyframes()) ids.push_back(entry.first);
      for (KeyFrameId k : ids) {
        for (auto& entry : map.keyframe(k)->walls) {
          if (entry.first == from) entry.first = to;
        }
      }
      map.walls().erase(from);
      ++merges;
      break;  // the iterators are stale; the next insertion tries again
    }
  }
  return merges;
}

}  // namespace bimslam::slam
