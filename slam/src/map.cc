#include "bimslam/slam/map.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace bimslam::slam {

ScalePyramid::ScalePyramid(int levels, double factor) : scale_factor(factor), log_scale_factor(std::log(factor)) {
  assert(levels > 0 && factor > 1.0);
  scale.resize(levels);
  inv_scale.resize(levels);
  sigma2.resize(levels);
  inv_sigma2.resize(levels);
  for (int l = 0; l < levels; ++l) {
    scale[l] = std::pow(factor, l);
    inv_scale[l] = 1.0 / scale[l];
    sigma2[l] = scale[l] * scale[l];
    inv_sigma2[l] = 1.0 / sigma2[l];
  }
}

int MapPoint::PredictLevel(double distance, const ScalePyramid& pyramid) const {
  const double ratio = max_distance / std::max(distance, 1e-9);
  const int level = static_cast<int>(std::ceil(std::log(ratio) / pyramid.log_scale_factor));
  return std::clamp(level, 0, pyramid.levels() - 1);
}

int Map::ObservationWeight(const MapPoint& p) const {
  int weight = 0;
  for (const auto& [kf_id, feature] : p.observations) {
    const KeyFrame* kf = keyframe(kf_id);
    if (kf) weight += kf->features.keypoints[feature].has_depth() ? 2 : 1;
  }
  return weight;
}

int Map::TrackedPoints(KeyFrameId kf_id, int min_weight) const {
  const KeyFrame* kf = keyframe(kf_id);
  if (!kf) return 0;
  int n = 0;
  for (PointId point_id : kf->points) {
    const MapPoint* p = point_id == kNoId ? nullptr : point(point_id);
    if (p && ObservationWeight(*p) >= min_weight) ++n;
  }
  return n;
}

KeyFrame& Map::AddKeyFrame(std::int64_t t_ns, const Pose& T_c_w, Features features) {
  const KeyFrameId id = next_keyframe_id_++;
  KeyFrame& kf = keyframes_[id];
  kf.id = id;
  kf.t_ns = t_ns;
  kf.T_c_w = T_c_w;
  kf.points.assign(features.size(), kNoId);
  kf.features = std::move(features);
  return kf;
}

PointId Map::AddPoint(const Eigen::Vector3d& p_w, KeyFrameId kf, int feature) {
  const PointId id = next_point_id_++;
  MapPoint& p = points_[id];
  p.id = id;
  p.p_w = p_w;
  p.reference_keyframe = kf;
  p.first_keyframe = kf;
  AddObservation(id, kf, feature);
  UpdatePointDescription(id);
  return id;
}

void Map::AddObservation(PointId point_id, KeyFrameId kf_id, int feature) {
  MapPoint& p = points_.at(point_id);
  KeyFrame& kf = keyframes_.at(kf_id);
  assert(feature >= 0 && feature < static_cast<int>(kf.points.size()));
  if (kf.points[feature] != kNoId && kf.points[feature] != point_id) {
    // The feature moves to the new point: the old one loses this observation as any erased one
    // does (a new reference keyframe, or the point gone with its last observation).
    EraseObservation(kf.points[feature], kf_id);
  }
  const auto existing = p.observations.find(kf_id);
  if (existing != p.observations.end() && existing->second != feature) kf.points[existing->second] = kNoId;
  p.observations[kf_id] = feature;
  kf.points[feature] = point_id;
}

void Map::EraseObservation(PointId point_id, KeyFrameId kf_id) {
  MapPoint* p = point(point_id);
  if (!p) return;
  const auto it = p->observations.find(kf_id);
  if (it == p->observations.end()) return;
  KeyFrame* kf = keyframe(kf_id);
  if (kf) kf->points[it->second] = kNoId;
  p->observations.erase(it);
  if (p->observations.empty()) {
    points_.erase(point_id);
    return;
  }
  if (p->reference_keyframe == kf_id) p->reference_keyframe = p->observations.begin()->first;
}

void Map::ErasePoint(PointId point_id) {
  MapPoint* p = point(point_id);
  if (!p) return;
  for (const auto& [kf_id, feature] : p->observations) {
    KeyFrame* kf = keyframe(kf_id);
    if (kf) kf->points[feature] = kNoId;
  }
  points_.erase(point_id);
}

void Map::EraseKeyFrame(KeyFrameId kf_id) {
  KeyFrame* kf = keyframe(kf_id);
  if (!kf) return;
  // Where the erased keyframe's pose chain goes on (KeyFramePose): its parent, or for one
  // without (a map's first keyframe, unprotected once a merge puts an older map's keyframes
  // before it) the keyframe that shares most points with it. Its frames then keep moving with
  // the map under later corrections; only a keyframe sharing nothing keeps its last absolute
  // pose. Each record names a keyframe alive when it is made, so the chains have no cycle.
  const KeyFrame* anchor = keyframe(kf->parent);
  if (!anchor) {
    const std::vector<KeyFrameId> best = BestCovisible(kf_id, 1);
    if (!best.empty()) anchor = keyframe(best.front());
  }
  const Erased record = anchor ? Erased{anchor->id, kf->T_c_w * anchor->T_c_w.Inverse()} : Erased{kNoId, kf->T_c_w};
  const std::vector<PointId> seen = kf->points;
  for (PointId id : seen) {
    if (id != kNoId) EraseObservation(id, kf_id);
  }
  for (const auto& [other, weight] : kf->covisibility) {
    KeyFrame* o = keyframe(other);
    if (o) o->covisibility.erase(kf_id);
  }
  for (const auto& [wall, observation] : kf->walls) {
    const auto it = walls_.find(wall);
    if (it != walls_.end()) --it->second.observations;
  }
  // Children adopt the best covisible keyframe still there and older than they are as their
  // parent, or else the erased one's parent: a parent is always older than its child, so the
  // parents never form a cycle.
  for (auto& [id, other] : keyframes_) {
    if (other.parent != kf_id) continue;
    other.parent = kNoId;
    for (KeyFrameId candidate : BestCovisible(id, 5)) {
      if (candidate != kf_id && candidate < id) {
        other.parent = candidate;
        break;
      }
    }
    if (other.parent == kNoId) other.parent = kf->parent;
  }
  erased_[kf_id] = record;
  keyframes_.erase(kf_id);
}

void Map::ReplacePoint(PointId from, PointId to) {
  if (from == to) return;
  MapPoint* a = point(from);
  MapPoint* b = point(to);
  if (!a || !b) return;
  const std::map<KeyFrameId, int> observations = a->observations;
  b->visible += a->visible;
  b->found += a->found;
  points_.erase(from);
  for (const auto& [kf_id, feature] : observations) {
    KeyFrame* kf = keyframe(kf_id);
    if (!kf) continue;
    kf->points[feature] = kNoId;
    if (!b->observations.count(kf_id)) AddObservation(to, kf_id, feature);
  }
  UpdatePointDescription(to);
}

void Map::UpdatePointDescription(PointId point_id) {
  MapPoint* p = point(point_id);
  if (!p || p->observations.empty()) return;
  std::vector<const Descriptor*> descriptors;
  Eigen::Vector3d direction_sum = Eigen::Vector3d::Zero();
  for (const auto& [kf_id, feature] : p->observations) {
    const KeyFrame& kf = keyframes_.at(kf_id);
    descriptors.push_back(&kf.features.descriptors[feature]);
    direction_sum += (p->p_w - kf.Centre()).normalized();
  }
  // The descriptor with the least median distance to the others.
  int best = 0, best_median = 1 << 30;
  const int n = static_cast<int>(descriptors.size());
  std::vector<int> distances(n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) distances[j] = HammingDistance(*descriptors[i], *descriptors[j]);
    std::nth_element(distances.begin(), distances.begin() + (n - 1) / 2, distances.end());
    const int median = distances[(n - 1) / 2];
    if (median < best_median) {
      best_median = median;
      best = i;
    }
  }
  p->descriptor = *descriptors[best];
  if (direction_sum.norm() > 0.0) p->view_direction_w = direction_sum.normalized();

  const KeyFrame& ref = keyframes_.at(p->reference_keyframe);
  const int octave = ref.features.keypoints[p->observations.at(ref.id)].octave;
  const double distance = (p->p_w - ref.Centre()).norm();
  p->max_distance = distance * pyramid_.scale[octave];
  p->min_distance = p->max_distance / pyramid_.scale[pyramid_.levels() - 1];
}

void Map::UpdateCovisibility(KeyFrameId kf_id) {
  KeyFrame& kf = keyframes_.at(kf_id);
  std::map<KeyFrameId, int> counts;
  for (PointId id : kf.points) {
    if (id == kNoId) continue;
    const MapPoint* p = point(id);
    if (!p) continue;
    for (const auto& [other, feature] : p->observations) {
      if (other != kf_id) ++counts[other];
    }
  }
  for (const auto& [other, weight] : kf.covisibility) {
    KeyFrame* o = keyframe(other);
    if (o) o->covisibility.erase(kf_id);
  }
  kf.covisibility.clear();
  constexpr int kMinShared = 15;
  KeyFrameId best = kNoId;
  int best_weight = 0;
  for (const auto& [other, weight] : counts) {
    if (weight > best_weight) {
      best_weight = weight;
      best = other;
    }
    if (weight < kMinShared) continue;
    kf.covisibility[other] = weight;
    keyframes_.at(other).covisibility[kf_id] = weight;
  }
  if (kf.covisibility.empty() && best != kNoId) {
    kf.covisibility[best] = best_weight;
    keyframes_.at(best).covisibility[kf_id] = best_weight;
  }
  if (kf.parent == kNoId && best != kNoId && best < kf_id) kf.parent = best;
}

std::vector<KeyFrameId> Map::BestCovisible(KeyFrameId kf_id, int n) const {
  const KeyFrame* kf = keyframe(kf_id);
  if (!kf) return {};
  std::vector<std::pair<int, KeyFrameId>> ranked;
  for (const auto& [other, weight] : kf->covisibility) ranked.emplace_back(-weight, other);
  std::sort(ranked.begin(), ranked.end());
  std::vector<KeyFrameId> out;
  for (const auto& [w, id] : ranked) {
    if (static_cast<int>(out.size()) >= n) break;
    out.push_back(id);
  }
  return out;
}

std::optional<Pose> Map::KeyFramePose(KeyFrameId id) const {
  Pose T_kf_id = Pose::Identity();  // accumulated T_kf_current
  KeyFrameId current = id;
  while (true) {
    if (const KeyFrame* kf = keyframe(current)) return T_kf_id * kf->T_c_w;
    const auto it = erased_.find(current);
    if (it == erased_.end()) return std::nullopt;
    T_kf_id = T_kf_id * it->second.T_kf_parent;
    if (it->second.parent == kNoId) return T_kf_id;
    current = it->second.parent;
  }
}

KeyFrame* Map::keyframe(KeyFrameId id) {
  const auto it = keyframes_.find(id);
  return it == keyframes_.end() ? nullptr : &it->second;
}
const KeyFrame* Map::keyframe(KeyFrameId id) const {
  const auto it = keyframes_.find(id);
  return it == keyframes_.end() ? nullptr : &it->second;
}
MapPoint* Map::point(PointId id) {
  const auto it = points_.find(id);
  return it == points_.end() ? nullptr : &it->second;
}
const MapPoint* Map::point(PointId id) const {
  const auto it = points_.find(id);
  return it == points_.end() ? nullptr : &it->second;
}

void Map::Absorb(Map&& other, const Pose& T_this_other) {
  const Pose T_other_this = T_this_other.Inverse();
  for (auto& [id, kf] : other.keyframes_) {
    kf.T_c_w = kf.T_c_w * T_other_this;
    const bool inserted = keyframes_.emplace(id, std::move(kf)).second;
    assert(inserted);
    (void)inserted;
  }
  for (auto& [id, p] : other.points_) {
    p.p_w = T_this_other * p.p_w;
    p.view_direction_w = T_this_other.rotation() * p.view_direction_w;
    const bool inserted = points_.emplace(id, std::move(p)).second;
    assert(inserted);
    (void)inserted;
  }
  for (auto& [id, e] : other.erased_) {
    if (e.parent == kNoId) e.T_kf_parent = e.T_kf_parent * T_other_this;  // there, T_kf_w
    erased_.emplace(id, e);
  }
  for (const auto& [id, w] : other.walls_) walls_.emplace(id, MovedWall(w, T_this_other));
  next_keyframe_id_ = std::max(next_keyframe_id_, other.next_keyframe_id_);
  next_point_id_ = std::max(next_point_id_, other.next_point_id_);
  next_wall_id_ = std::max(next_wall_id_, other.next_wall_id_);
  other.keyframes_.clear();
  other.points_.clear();
  other.erased_.clear();
  other.walls_.clear();
}

void Map::Clear() {
  keyframes_.clear();
  points_.clear();
  erased_.clear();
  walls_.clear();
}

}  // namespace bimslam::slam
