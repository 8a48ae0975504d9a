#include "bimslam/bench/wall_eval.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace bimslam::bench {

std::vector<std::string> CoplanarTolerance::Validate() const {
  std::vector<std::string> problems;
  if (!(angle_rad >= 0.0) || angle_rad > 3.14159265358979323846) problems.push_back("angle_rad must be in [0, pi]");
  if (!(distance_m >= 0.0)) problems.push_back("distance_m must not be negative");
  return problems;
}

bool FacesCoplanar(const bim::Wall& a, int face_a, const bim::Wall& b, int face_b, const CoplanarTolerance& tolerance) {
  const Plane pa = a.face(face_a), pb = b.face(face_b);
  const double cos_angle = std::clamp(pa.normal().dot(pb.normal()), -1.0, 1.0);
  if (std::acos(cos_angle) > tolerance.angle_rad) return false;
  // Both ways: a small angle between long walls far apart is not coplanarity.
  return std::abs(pb.SignedDistance(a.face_centroid(face_a))) <= tolerance.distance_m &&
         std::abs(pa.SignedDistance(b.face_centroid(face_b))) <= tolerance.distance_m;
}

WallMatchingResult ScoreWallMatching(const std::vector<WallMatchRecord>& records, const bim::Model& plan,
                                     const CoplanarTolerance& tolerance) {
  assert(tolerance.Validate().empty());
  WallMatchingResult result;
  result.detected = records.size();
  for (const WallMatchRecord& r : records) {
    assert(!r.truth_wall || *r.truth_wall < plan.walls.size());
    assert(!r.predicted_wall || *r.predicted_wall < plan.walls.size());
    WallMatchOutcome o{r};
    o.matched = r.predicted_wall.has_value();
    // The prediction is that wall, and that face when both faces are known.
    const auto predicts = [&r](size_t wall, int face) {
      return *r.predicted_wall == wall && (face == 0 || r.predicted_face == 0 || r.predicted_face == face);
    };
    if (o.matched && r.truth_wall) o.correct = predicts(*r.truth_wall, r.truth_face);
    const std::optional<size_t> plane_wall = r.plane_wall ? r.plane_wall : r.truth_wall;
    const int plane_face = r.plane_wall ? r.plane_face : r.truth_face;
    if (o.matched && plane_wall) {
      assert(*plane_wall < plan.walls.size());
      const bool faces_known = plane_face != 0 && r.predicted_face != 0;
      o.correct_coplanar = o.correct || predicts(*plane_wall, plane_face) ||
                           (faces_known && FacesCoplanar(plan.walls[*plane_wall], plane_face,
                                                         plan.walls[*r.predicted_wall], r.predicted_face, tolerance));
    }
    if (o.matched && !r.truth_wall) ++(plane_wall ? result.matched_spread : result.matched_not_a_wall);
    result.matched += o.matched;
    result.correct += o.correct;
    result.correct_coplanar += o.correct_coplanar;
    result.walls.push_back(std::move(o));
  }
  if (result.matched) {
    result.precision = static_cast<double>(result.correct) / result.matched;
    result.precision_coplanar = static_cast<double>(result.correct_coplanar) / result.matched;
  }
  if (result.detected) result.match_rate = static_cast<double>(result.matched) / result.detected;
  return result;
}

void WallLabelVotes::Add(std::int32_t wall_index, int face, size_t count) {
  if (wall_index < 0) face = 0;
  votes_[{wall_index < 0 ? -1 : wall_index, face}] += count;
  total_ += count;
}

std::optional<std::pair<size_t, int>> WallLabelVotes::Majority(double min_fraction) const {
  const std::pair<std::int32_t, int>* best = nullptr;
  size_t best_count = 0;
  for (const auto& [key, count] : votes_) {
    if (count > best_count) {  // ties go to the lower wall index (map order): deterministic
      best = &key;
      best_count = count;
    }
  }
  if (!best || best->first < 0 || static_cast<double>(best_count) < min_fraction * static_cast<double>(total_)) {
    return std::nullopt;
  }
  return std::make_pair(static_cast<size_t>(best->first), best->second);
}

std::optional<std::pair<size_t, int>> WallLabelVotes::CoplanarMajority(const bim::Model& plan, double min_fraction,
                                                                       const CoplanarTolerance& tolerance) const {
  const std::pair<std::int32_t, int>* best = nullptr;
  size_t best_count = 0;
  for (const auto& [key, count] : votes_) {
    if (key.first < 0 || key.second == 0 || count <= best_count) continue;  // ties: the lower index
    size_t plane = 0;
    for (const auto& [other, other_count] : votes_) {
      if (other.first < 0 || other.second == 0) continue;
      if (other == key ||
          FacesCoplanar(plan.walls[key.first], key.second, plan.walls[other.first], other.second, tolerance)) {
        plane += other_count;
      }
    }
    if (static_cast<double>(plane) < min_fraction * static_cast<double>(total_)) continue;
    best = &key;
    best_count = count;
  }
  if (!best) return std::nullopt;
  return std::make_pair(static_cast<size_t>(best->first), best->second);
}

}  // namespace bimslam::bench
