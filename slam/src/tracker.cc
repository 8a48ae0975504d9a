#include "tracker.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "backend/optimizer.h"
#include "frontend/matcher.h"
#include "walls/wall_mapper.h"

namespace bimslam::slam {
namespace {

Eigen::Vector3d Backproject(const Keypoint& k, const PinholeIntrinsics& in) {
  const double z = k.depth;
  return Eigen::Vector3d((k.uv_undistorted.x() - in.cx) * z / in.fx, (k.uv_undistorted.y() - in.cy) * z / in.fy, z);
}

// Keypoints with depth, nearest first (ties by index).
std::vector<std::pair<double, int>> ByDepth(const Features& f) {
  std::vector<std::pair<double, int>> out;
  for (int i = 0; i < static_cast<int>(f.size()); ++i) {
    if (f.keypoints[i].has_depth()) out.emplace_back(f.keypoints[i].depth, i);
  }
  std::sort(out.begin(), out.end());
  return out;
}

// ORB-SLAM's rule for points from depth: every keypoint closer than the close depth, and at
// least the 100 nearest.
constexpr int kMinDepthPoints = 100;

// The camera centre's velocity is averaged over this long, for the translation carried on
// through a loss: long enough to average the tracked poses' millimetre noise (~0.05 m/s frame
// to frame at 15 Hz), short enough not to lag a walker's acceleration (~0.3 m/s^2: 0.06 m/s).
constexpr double kVelocitySmoothingS = 0.2;
// How far the velocity of a handheld camera may change during a loss (a walker at a site's
// slow pace, 0.5 m/s, stopping or starting), and the depth its error is seen at (the site's
// typical 2.5 m): the search window after a loss widens by fx * kSpeedChange * t / kTypicalDepth.
constexpr double kSpeedChangeMPerS = 0.5;
constexpr double kTypicalDepthM = 2.5;
// A dead-reckoning step against the gyro and the velocity: the gyro's rotation over one frame
// is good to ~0.01 degree and a good ICP solve's to ~0.1; its translation to ~1 cm on the D435i's
// depth, and the velocity changes by kSpeedChange at most over a frame's time.
constexpr double kDeadReckonTurnToleranceRad = 2.0 * 3.14159265358979323846 / 180.0;
constexpr double kDeadReckonStepToleranceM = 0.02;
// A relocalisation against the gyro-propagated attitude: the gyro's bias (~0.5 deg/s
// uncalibrated) over the few seconds of a loss, plus the relocalised pose's own error.
constexpr double kGyroTurnToleranceRad = 0.1;
// Added to the propagation's translation bound: the relocalised pose's own error.
constexpr double kPlausibleMarginM = 0.3;

// How far apart two camera poses are: the centres' distance and the turn between them.
struct Separation {
  double moved, turned;
};
Separation Between(const Pose& a_c_w, const Pose& b_c_w) {
  return {(a_c_w.Inverse().translation() - b_c_w.Inverse().translation()).norm(),
          Eigen::AngleAxisd((a_c_w * b_c_w.Inverse()).quaternion()).angle()};
}

}  // namespace

Tracker::Tracker(const TrackerOptions& options, const WallsOptions& walls, const CameraModel& camera,
                 const ScalePyramid& pyramid)
    : options_(options),
      walls_(walls),
      camera_(camera),
      pyramid_(pyramid),
      intrinsics_{camera.fx, camera.fy, camera.cx, camera.cy, options.virtual_baseline_m * camera.fx},
      close_depth_m_(options.close_depth_baselines * options.virtual_baseline_m),
      gyro_(options.imu.bias_time_constant_s) {}

const Eigen::Vector3d* Tracker::PointPosition(const Map& map, PointId id) const {
  if (IsTemporary(id)) {
    const size_t index = static_cast<size_t>(kTemporaryBase - id);
    return index < temporary_points_.size() ? &temporary_points_[index] : nullptr;
  }
  const MapPoint* p = map.point(id);
  return p ? &p->p_w : nullptr;
}

TrackOutcome Tracker::Track(Frame frame, Map& map, bool mapping_idle) {
  FollowMap(map);
  TrackOutcome out = TrackFrame(std::move(frame), map, mapping_idle);
  const KeyFrame* reference = map.keyframe(reference_keyframe_);
  if (reference) {
    reference_seen_ = std::make_pair(reference_keyframe_, reference->T_c_w);
  } else {
    reference_seen_.reset();
  }
  return out;
}

void Tracker::FollowMap(const Map& map) {
  if (!reference_seen_) return;
  const KeyFrame* kf = map.keyframe(reference_seen_->first);
  if (!kf) return;
  const Pose& then = reference_seen_->second;
  if (kf->T_c_w.quaternion().coeffs() == then.quaternion().coeffs() && kf->T_c_w.translation() == then.translation()) {
    return;
  }
  ApplyCorrection(kf->T_c_w.Inverse() * then);
}

TrackOutcome Tracker::TrackFrame(Frame frame, Map& map, bool mapping_idle) {
  current_ = std::move(frame);
  current_.points.assign(current_.features.size(), kNoId);
  current_.outlier.assign(current_.features.size(), false);
  ++frames_since_keyframe_;
  ++frames_since_relocalisation_;
  // A keyframe each time one is made (with the points the mapper gave it since), not all of
  // them at the first loss.
  SyncPlaces(map);
  previous_had_pose_ = state_ == State::kOk || state_ == State::kDeadReckoning;
  gyro_step_.reset();
  // Every frame steps the integrator (a frame without samples too: its interval must not be
  // folded into the next one's); a camera without an IMU never gets a rotation from it.
  if (options_.imu.enabled) gyro_step_ = gyro_.Step(current_.imu, current_.t_ns);
  // The gyro's rotation since the last frame with a pose: this step, or the chain of them
  // through a loss (broken by a frame without samples).
  if (previous_had_pose_ || !gyro_step_) {
    R_last_cur_ = gyro_step_;
  } else if (R_last_cur_) {
    R_last_cur_ = *R_last_cur_ * *gyro_step_;
  }
  TrackOutcome out;
  if (state_ == State::kNoMap) {
    // After a loss the new map starts where the gyro carried the camera meanwhile.
    if (new_map_pending_) initial_T_c_w_ = PropagatedPose().value_or(initial_T_c_w_);
    const double reach = Reach();  // before the new keyframe makes this frame the last with a pose
    if (Initialise(map, &out)) {
      if (new_map_pending_) {
        out.status = TrackStatus::kNewMap;
        if (KeyFrame* kf = map.keyframe(out.new_keyframe)) kf->start_reach_m = reach;
      }
      new_map_pending_ = false;
    } else {
      // Before the first map nothing was tracked yet; after a loss the camera is still lost.
      out.status = new_map_pending_ ? TrackStatus::kLost : TrackStatus::kNotInitialised;
      out.T_c_w = initial_T_c_w_;
    }
    return out;
  }

  bool ok = false;
  if (state_ == State::kOk) {
    if (velocity_ && frames_since_relocalisation_ > 2) ok = TrackWithMotionModel(map);
    if (!ok) ok = TrackReferenceKeyFrame(map);
    if (ok) ok = TrackLocalMap(map);
    out.status = ok ? TrackStatus::kTracked : TrackStatus::kLost;
  } else if (state_ == State::kDeadReckoning) {
    // The odometry's motion predicts the pose; the map's points near it are searched for.
    // The odometry's drift over a few frames is centimetres: a wide window, as after a fast move.
    current_.T_c_w = PredictedMotion() * last_.T_c_w;
    ok = TrackFromPrediction(map);
    out.status = ok ? TrackStatus::kRelocalised : TrackStatus::kLost;
    if (!ok && dead_reckoned_frames_ >= options_.dead_reckoning.frames_before_keyframe) {
      // Features enough but not the map's: a part the map does not cover. A keyframe starts
      // here at the predicted pose (where the failed search left it), in the same map, linked
      // loosely to the last keyframe.
      const int gap = dead_reckoned_frames_;
      if (KeyFrame* kf = Reanchor(map, &out)) {
        kf->dead_reckoned_frames = gap;
        dead_reckoned_frames_ = 0;
        return out;
      }
    }
  } else {
    // With a gyro the map is first searched around where it carried the camera, in a window
    // as wide as the translation's uncertainty since the last pose.
    const std::optional<Pose> propagated = PropagatedPose();
    const bool searching = GyroSearching();
    if (searching) {
      current_.T_c_w = *propagated;
      const int since = frames_since_relocalisation_;
      frames_since_relocalisation_ = 0;  // the local map then asks as many inliers as a relocalisation
      ok = TrackFromPrediction(map, 20.0 + intrinsics_.fx * PropagationUncertaintyM() / kTypicalDepthM) &&
           PlausibleAfterLoss();
      if (!ok) frames_since_relocalisation_ = since;
    }
    if (!ok) {
      ok = Relocalise(map);
      if (ok) {
        frames_since_relocalisation_ = 0;
        ok = TrackLocalMap(map);
      }
      if (ok && !PlausibleAfterLoss()) ok = false;
    }
    out.status = ok ? TrackStatus::kRelocalised : TrackStatus::kLost;
    if (!ok && searching && lost_frames_ >= options_.dead_reckoning.frames_before_keyframe) {
      // Features enough but not the map's (a part it does not cover): a keyframe starts at the
      // gyro-propagated pose, in the same map, linked to the last keyframe as loosely as the
      // gap's translation is known. The map keeps its walls and its BIM alignment.
      current_.T_c_w = *propagated;
      const double sigma = PropagationUncertaintyM();
      if (KeyFrame* kf = Reanchor(map, &out)) {
        kf->propagated_sigma_m = sigma;
        kf->dead_reckoned_frames = dead_reckoned_frames_;  // before the loss, since the last pose in the map
        dead_reckoned_frames_ = 0;
        lost_frames_ = 0;
        return out;
      }
    }
  }

  if (!ok) {
    if (state_ != State::kLost) lost_frames_ = 0;
    state_ = State::kLost;
    ++lost_frames_;
    out.T_c_w = PropagatedPose().value_or(last_.T_c_w);
    out.reference_keyframe = reference_keyframe_;
    return out;
  }

  // After dead reckoning the pose difference holds the correction the map just made; the
  // odometry's last step is the better guess of the motion.
  if (state_ != State::kDeadReckoning) velocity_ = current_.T_c_w * last_.T_c_w.Inverse();
  if (state_ == State::kOk && previous_had_pose_ && gyro_step_) {
    // Tracked to tracked: the features' rotation refines the gyro's bias.
    gyro_.Observe(last_.T_c_w.rotation() * current_.T_c_w.rotation().transpose(), *gyro_step_, SecondsSinceLastPose());
  }
  NoteMotion();
  state_ = State::kOk;
  lost_frames_ = 0;
  dead_reckoned_frames_ = 0;
  if (NeedKeyFrame(map, mapping_idle)) out.new_keyframe = MakeKeyFrame(map);
  for (int i = 0; i < static_cast<int>(current_.points.size()); ++i) {
    if (current_.outlier[i]) current_.points[i] = kNoId;
  }
  MakeTemporaryPoints(map);
  out.T_c_w = current_.T_c_w;
  out.inliers = inliers_;
  out.reference_keyframe = reference_keyframe_;
  last_ = current_;
  return out;
}

bool Tracker::WantsNewMap() const {
  if (state_ != State::kLost || lost_frames_ <= options_.lost_frames_before_new_map) return false;
  // With a gyro the search around the propagated pose goes on for max_lost_s.
  return !GyroSearching();
}

TrackOutcome Tracker::StartNewMap(Map& map) {
  // The new map starts where the camera was last known, or where the gyro carried it since;
  // the old map is gone (the caller kept what it needed of it).
  initial_T_c_w_ = PropagatedPose().value_or(last_.T_c_w);
  state_ = State::kNoMap;
  velocity_.reset();
  temporary_points_.clear();
  reference_keyframe_ = last_keyframe_ = kNoId;
  reference_seen_.reset();
  TrackOutcome out;
  out.map_reset = true;
  const double reach = Reach();
  if (Initialise(map, &out)) {
    out.status = TrackStatus::kNewMap;
    if (KeyFrame* kf = map.keyframe(out.new_keyframe)) kf->start_reach_m = reach;
  } else {
    new_map_pending_ = true;
    out.status = TrackStatus::kLost;
    out.T_c_w = initial_T_c_w_;
  }
  return out;
}

bool Tracker::Initialise(Map& map, TrackOutcome* out) {
  current_.T_c_w = initial_T_c_w_;
  if (!StartKeyFrameHere(map, options_.min_initial_keypoints, out)) return false;
  velocity_.reset();
  out->status = TrackStatus::kInitialised;
  return true;
}

double Tracker::Reach() const {
  // As far as a relocalisation after the loss is let move from the propagated pose.
  return PropagatedPose() ? PropagationUncertaintyM() + kPlausibleMarginM : std::numeric_limits<double>::infinity();
}

KeyFrame* Tracker::Reanchor(Map& map, TrackOutcome* out) {
  const KeyFrameId previous = last_keyframe_;
  if (!StartKeyFrameHere(map, options_.dead_reckoning.min_keyframe_keypoints, out)) return nullptr;
  KeyFrame* kf = map.keyframe(out->new_keyframe);
  const KeyFrame* before = map.keyframe(previous);
  kf->parent = before ? previous : kNoId;
  if (before) kf->gap_link = std::make_pair(previous, kf->T_c_w * before->T_c_w.Inverse());
  out->status = TrackStatus::kReanchored;
  return kf;
}

double Tracker::PropagationUncertaintyM() const {
  const double gap = std::max(0.0, SecondsSinceLastPose());
  const double extrapolated = std::min(gap, options_.imu.max_extrapolated_s);
  return kSpeedChangeMPerS * extrapolated + options_.relocalisation_max_speed_m_s * (gap - extrapolated);
}

Pose Tracker::PredictedMotion() const {
  const Pose velocity = velocity_.value_or(Pose());
  if (!R_last_cur_ || !previous_had_pose_) return velocity;
  // The camera's displacement in the last frame's axes, kept; the rotation, the gyro's.
  const Eigen::Vector3d d_last = -(velocity.rotation().transpose() * velocity.translation());
  const Eigen::Matrix3d R_cur_last = R_last_cur_->transpose();
  return Pose(R_cur_last, -(R_cur_last * d_last));
}

std::optional<Pose> Tracker::PropagatedPose() const {
  if (!R_last_cur_) return std::nullopt;
  const Pose T_w_last = last_.T_c_w.Inverse();
  const double dt = std::clamp(SecondsSinceLastPose(), 0.0, options_.imu.max_extrapolated_s);
  return Pose(T_w_last.rotation() * *R_last_cur_, T_w_last.translation() + velocity_w_ * dt).Inverse();
}

void Tracker::NoteMotion() {
  const double dt = SecondsSinceLastPose();
  if (!previous_had_pose_ || !(dt > 0.0)) {
    velocity_w_.setZero();
    return;
  }
  const Eigen::Vector3d v = (current_.T_c_w.Inverse().translation() - last_.T_c_w.Inverse().translation()) / dt;
  velocity_w_ += std::min(1.0, dt / kVelocitySmoothingS) * (v - velocity_w_);
}

bool Tracker::PlausibleAfterLoss() const {
  // last_ is the last frame with a pose (a map always has one: its first keyframe's).
  const double dt = SecondsSinceLastPose();
  if (!(dt >= 0.0) || dt > options_.relocalisation_local_s) return true;  // a long loss: anywhere
  if (const std::optional<Pose> propagated = PropagatedPose()) {
    // With the gyro the pose is known far better than a handheld camera's reach: the turn to
    // the gyro's error, the centre to a change of walking speed while extrapolated and to the
    // full speed after that. A repetitive site's next room, metres away, is refused.
    const Separation s = Between(current_.T_c_w, *propagated);
    return s.moved <= PropagationUncertaintyM() + kPlausibleMarginM && s.turned <= kGyroTurnToleranceRad;
  }
  const Separation s = Between(current_.T_c_w, last_.T_c_w);
  return s.moved <= options_.relocalisation_max_speed_m_s * dt + 0.3 &&
         s.turned <= options_.relocalisation_max_turn_rad_s * dt + 0.3;
}

bool Tracker::CanDeadReckon() const {
  return options_.dead_reckoning.enabled && previous_had_pose_ && state_ == State::kLost &&
         dead_reckoned_frames_ < options_.dead_reckoning.max_frames;
}

bool Tracker::AgreesWithPropagation(const Pose& T_current_last) const {
  const std::optional<Pose> propagated = PropagatedPose();
  if (!propagated || !previous_had_pose_) return true;
  const Separation s = Between(T_current_last * last_.T_c_w, *propagated);
  return s.turned <= kDeadReckonTurnToleranceRad &&
         s.moved <= kSpeedChangeMPerS * SecondsSinceLastPose() + kDeadReckonStepToleranceM;
}

TrackOutcome Tracker::DeadReckon(const Pose& T_current_last) {
  TrackOutcome out;
  current_.T_c_w = T_current_last * last_.T_c_w;
  NoteMotion();
  // The frame becomes the last one, with no map points (the motion model has nothing to
  // project; the next frame searches the map around the predicted pose instead).
  std::fill(current_.points.begin(), current_.points.end(), kNoId);
  temporary_points_.clear();
  velocity_ = T_current_last;
  state_ = State::kDeadReckoning;
  ++dead_reckoned_frames_;
  lost_frames_ = 0;
  last_ = current_;
  out.status = TrackStatus::kDeadReckoned;
  out.T_c_w = current_.T_c_w;
  out.reference_keyframe = reference_keyframe_;
  return out;
}

bool Tracker::TrackFromPrediction(Map& map, double radius_px) {
  // The keyframes that may see what the camera sees: centres within 4 m of the predicted
  // centre (the depth's useful range) and looking within 60 degrees of its way, nearest first.
  const Pose T_w_c = current_.T_c_w.Inverse();
  const Eigen::Vector3d centre = T_w_c.translation();
  const Eigen::Vector3d axis = T_w_c.rotation().col(2);
  std::vector<std::pair<double, KeyFrameId>> near;
  for (const auto& [id, kf] : map.keyframes()) {
    const Pose T_w_k = kf.T_c_w.Inverse();
    const double d = (T_w_k.translation() - centre).norm();
    if (d < 4.0 && T_w_k.rotation().col(2).dot(axis) > 0.5) near.emplace_back(d, id);
  }
  std::sort(near.begin(), near.end());
  if (near.size() > 10) near.resize(10);
  std::set<PointId> considered;
  std::vector<ProjectedPoint> candidates;
  for (const auto& [d, kf_id] : near) {
    for (PointId id : map.keyframe(kf_id)->points) {
      if (id == kNoId || !considered.insert(id).second) continue;
      const MapPoint& p = *map.point(id);
      Eigen::Vector2d uv;
      if (!ProjectToPixel(current_.T_c_w * p.p_w, intrinsics_, &uv)) continue;
      if (uv.x() < 0.0 || uv.y() < 0.0 || uv.x() >= camera_.width || uv.y() >= camera_.height) continue;
      candidates.push_back(AtPredictedScale(p, (p.p_w - centre).norm(), pyramid_, radius_px));
    }
  }
  std::fill(current_.points.begin(), current_.points.end(), kNoId);
  ProjectionSearch search;
  search.check_orientation = true;
  const int n =
      SearchByProjection(current_.features, current_.T_c_w, intrinsics_, candidates, search, &current_.points);
  if (n < 20 && PlaneConstraints(map).size() < 2) return false;
  const Pose predicted = current_.T_c_w;
  if (const int in_map = OptimiseAndDropOutliers(map); in_map >= 10 || (in_map >= 5 && plane_inliers_ >= 2)) {
    if (TrackLocalMap(map)) return true;
  }
  current_.T_c_w = predicted;
  return false;
}

bool Tracker::StartKeyFrameHere(Map& map, int min_keypoints, TrackOutcome* out) {
  const auto with_depth = ByDepth(current_.features);
  if (static_cast<int>(with_depth.size()) < min_keypoints) return false;
  const Pose T_w_c = current_.T_c_w.Inverse();
  KeyFrame& kf = map.AddKeyFrame(current_.t_ns, current_.T_c_w, current_.features);
  for (const auto& [z, i] : with_depth) {
    current_.points[i] = map.AddPoint(T_w_c * Backproject(current_.features.keypoints[i], intrinsics_), kf.id, i);
  }
  if (walls_.enabled) InsertWallObservations(map, kf.id, current_.planes, walls_, Eigen::Vector3d::UnitZ());
  state_ = State::kOk;
  reference_keyframe_ = last_keyframe_ = kf.id;
  frames_since_keyframe_ = 0;
  inliers_ = static_cast<int>(with_depth.size());
  temporary_points_.clear();
  last_ = current_;
  out->T_c_w = current_.T_c_w;
  out->inliers = inliers_;
  out->new_keyframe = kf.id;
  out->reference_keyframe = kf.id;
  return true;
}

std::vector<PlaneConstraint> Tracker::PlaneConstraints(const Map& map) const {
  std::vector<PlaneConstraint> out;
  if (!walls_.enabled || !walls_.track_with_planes) return out;
  for (const PlaneObservation& o : current_.planes) {
    const WallId id = AssociateWall(map, o, current_.T_c_w, walls_, Eigen::Vector3d::UnitZ());
    if (id != kNoId) out.push_back({o, map.walls().at(id).plane_w});
  }
  return out;
}

int Tracker::OptimiseAndDropOutliers(const Map& map) {
  std::vector<PoseObservation> observations;
  std::vector<int> index;
  for (int i = 0; i < static_cast<int>(current_.points.size()); ++i) {
    if (current_.points[i] == kNoId) continue;
    const Eigen::Vector3d* p = PointPosition(map, current_.points[i]);
    if (!p) {
      current_.points[i] = kNoId;
      continue;
    }
    observations.push_back({*p, Measurement::Of(current_.features.keypoints[i])});
    index.push_back(i);
  }
  const std::vector<PlaneConstraint> planes = PlaneConstraints(map);
  plane_inliers_ = 0;
  if (observations.size() + 3 * planes.size() < 6) return 0;
  const PoseOptimization result =
      OptimizePose(current_.T_c_w, observations, intrinsics_, pyramid_, planes, walls_.wall_sigma_scale);
  current_.T_c_w = result.T_c_w;
  for (bool b : result.plane_inlier) plane_inliers_ += b ? 1 : 0;
  int in_map = 0;
  for (size_t j = 0; j < index.size(); ++j) {
    const int i = index[j];
    if (!result.inlier[j]) {
      current_.points[i] = kNoId;
      continue;
    }
    if (!IsTemporary(current_.points[i])) ++in_map;
  }
  return in_map;
}

bool Tracker::TrackWithMotionModel(const Map& map) {
  current_.T_c_w = *velocity_ * last_.T_c_w;
  std::vector<ProjectedPoint> points;
  for (int i = 0; i < static_cast<int>(last_.points.size()); ++i) {
    const PointId id = last_.points[i];
    if (id == kNoId) continue;
    const Eigen::Vector3d* p = PointPosition(map, id);
    if (!p) continue;
    const Keypoint& k = last_.features.keypoints[i];
    ProjectedPoint pp;
    pp.id = id;
    pp.p_w = *p;
    const MapPoint* mp = IsTemporary(id) ? nullptr : map.point(id);
    pp.descriptor = mp ? mp->descriptor : last_.features.descriptors[i];
    pp.min_level = std::max(0, k.octave - 1);
    pp.max_level = std::min(pyramid_.levels() - 1, k.octave + 1);
    pp.radius = 15.0 * pyramid_.scale[k.octave];
    pp.angle_deg = k.angle_deg;
    points.push_back(pp);
  }
  ProjectionSearch search;
  search.check_orientation = true;
  int n = SearchByProjection(current_.features, current_.T_c_w, intrinsics_, points, search, &current_.points);
  if (n < 20) {
    // A faster move than predicted: search twice as wide.
    std::fill(current_.points.begin(), current_.points.end(), kNoId);
    for (auto& pp : points) pp.radius *= 2.0;
    n = SearchByProjection(current_.features, current_.T_c_w, intrinsics_, points, search, &current_.points);
  }
  if (n < 20 && PlaneConstraints(map).size() < 2) return false;
  const int in_map = OptimiseAndDropOutliers(map);
  return in_map >= 10 || (in_map >= 5 && plane_inliers_ >= 2);
}

bool Tracker::TrackReferenceKeyFrame(const Map& map) {
  const KeyFrame* ref = map.keyframe(reference_keyframe_);
  if (!ref) return false;
  int n = 0;
  current_.points = MatchByDescriptor(ref->features, ref->points, current_.features, 0.7, &n);
  if (n < 15) return false;
  current_.T_c_w = last_.T_c_w;
  return OptimiseAndDropOutliers(map) >= 10;
}

bool Tracker::TrackLocalMap(Map& map) {
  for (PointId& id : current_.points) {
    if (IsTemporary(id) || (id != kNoId && !map.point(id))) id = kNoId;
  }
  // Local keyframes: those seeing the matched points, then their best covisible neighbours.
  std::map<KeyFrameId, int> votes;
  for (PointId id : current_.points) {
    if (id == kNoId) continue;
    for (const auto& [kf, feature] : map.point(id)->observations) ++votes[kf];
  }
  if (votes.empty()) return false;
  std::vector<std::pair<int, KeyFrameId>> ranked;
  for (const auto& [kf, v] : votes) ranked.emplace_back(-v, kf);
  std::sort(ranked.begin(), ranked.end());
  local_keyframes_.clear();
  std::set<KeyFrameId> in_local;
  for (const auto& [v, kf] : ranked) {
    if (static_cast<int>(local_keyframes_.size()) >= options_.local_keyframes_max) break;
    local_keyframes_.push_back(kf);
    in_local.insert(kf);
  }
  reference_keyframe_ = local_keyframes_.front();
  const size_t direct = local_keyframes_.size();
  for (size_t i = 0; i < direct && static_cast<int>(local_keyframes_.size()) < options_.local_keyframes_max; ++i) {
    for (KeyFrameId neighbour : map.BestCovisible(local_keyframes_[i], 10)) {
      if (in_local.insert(neighbour).second) local_keyframes_.push_back(neighbour);
      if (static_cast<int>(local_keyframes_.size()) >= options_.local_keyframes_max) break;
    }
  }

  // Local points in view, predicted at their scale.
  std::set<PointId> considered(current_.points.begin(), current_.points.end());
  for (PointId id : current_.points) {
    if (id != kNoId) ++map.point(id)->visible;
  }
  const Eigen::Vector3d centre = current_.T_c_w.Inverse().translation();
  const double th = frames_since_relocalisation_ < 2 ? 5.0 : 3.0;
  std::vector<ProjectedPoint> candidates;
  for (KeyFrameId kf_id : local_keyframes_) {
    for (PointId id : map.keyframe(kf_id)->points) {
      if (id == kNoId || !considered.insert(id).second) continue;
      MapPoint& p = *map.point(id);
      const Eigen::Vector3d p_c = current_.T_c_w * p.p_w;
      Eigen::Vector2d uv;
      if (!ProjectToPixel(p_c, intrinsics_, &uv)) continue;
      if (uv.x() < 0.0 || uv.y() < 0.0 || uv.x() >= camera_.width || uv.y() >= camera_.height) continue;
      const Eigen::Vector3d ray = p.p_w - centre;
      const double distance = ray.norm();
      if (distance < 0.8 * p.min_distance || distance > 1.2 * p.max_distance) continue;
      const double view_cos = ray.dot(p.view_direction_w) / distance;
      if (view_cos < 0.5) continue;
      ++p.visible;
      const int level = p.PredictLevel(distance, pyramid_);
      ProjectedPoint pp;
      pp.id = id;
      pp.p_w = p.p_w;
      pp.descriptor = p.descriptor;
      pp.min_level = std::max(0, level - 1);
      pp.max_level = level;
      pp.radius = th * pyramid_.scale[level] * (view_cos > 0.998 ? 2.5 : 4.0);
      candidates.push_back(pp);
    }
  }
  ProjectionSearch search;
  search.ratio = 0.8;
  SearchByProjection(current_.features, current_.T_c_w, intrinsics_, candidates, search, &current_.points);
  inliers_ = OptimiseAndDropOutliers(map);
  for (PointId id : current_.points) {
    if (id != kNoId) ++map.point(id)->found;
  }
  if (frames_since_relocalisation_ < options_.keyframe_max_interval_frames &&
      inliers_ < options_.min_inliers_after_relocalisation) {
    return false;
  }
  // On bare walls the planes carry the pose where the points alone would be too few.
  return inliers_ >= options_.min_inliers || (plane_inliers_ >= 2 && 3 * inliers_ >= options_.min_inliers);
}

int Tracker::CloseDepthKeypoints(bool tracked) const {
  int n = 0;
  for (int i = 0; i < static_cast<int>(current_.features.size()); ++i) {
    const Keypoint& k = current_.features.keypoints[i];
    if (!k.has_depth() || k.depth > close_depth_m_) continue;
    const bool is_tracked = current_.points[i] != kNoId && !IsTemporary(current_.points[i]);
    if (is_tracked == tracked) ++n;
  }
  return n;
}

bool Tracker::NeedKeyFrame(const Map& map, bool mapping_idle) const {
  const int keyframes = static_cast<int>(map.keyframes().size());
  if (frames_since_relocalisation_ < options_.keyframe_max_interval_frames &&
      keyframes > options_.keyframe_max_interval_frames) {
    return false;
  }
  if (!map.keyframe(reference_keyframe_)) return true;
  const int reference_matches = map.TrackedPoints(reference_keyframe_, keyframes <= 2 ? 2 : 3);
  // Close points carry the depth that keeps scale and translation well observed.
  const bool need_close = CloseDepthKeypoints(true) < 100 && CloseDepthKeypoints(false) > 70;
  const double ratio = keyframes < 2 ? 0.4 : options_.keyframe_tracked_ratio;
  const bool long_since = frames_since_keyframe_ >= options_.keyframe_max_interval_frames;
  const bool weak = inliers_ < 0.25 * reference_matches || need_close;
  const bool fewer = (inliers_ < ratio * reference_matches || need_close) && inliers_ > 15;
  return (long_since || mapping_idle || weak) && fewer;
}

KeyFrameId Tracker::MakeKeyFrame(Map& map) {
  KeyFrame& kf = map.AddKeyFrame(current_.t_ns, current_.T_c_w, current_.features);
  const KeyFrameId id = kf.id;
  for (int i = 0; i < static_cast<int>(current_.points.size()); ++i) {
    const PointId p = current_.points[i];
    if (p == kNoId || IsTemporary(p) || current_.outlier[i] || !map.point(p)) continue;
    map.AddObservation(p, id, i);
    map.UpdatePointDescription(p);
  }
  const Pose T_w_c = current_.T_c_w.Inverse();
  int count = 0;
  for (const auto& [z, i] : ByDepth(current_.features)) {
    if (current_.points[i] == kNoId || IsTemporary(current_.points[i])) {
      current_.points[i] = map.AddPoint(T_w_c * Backproject(current_.features.keypoints[i], intrinsics_), id, i);
    }
    ++count;
    if (z > close_depth_m_ && count > kMinDepthPoints) break;
  }
  map.UpdateCovisibility(id);
  if (walls_.enabled) InsertWallObservations(map, id, current_.planes, walls_, Eigen::Vector3d::UnitZ());
  reference_keyframe_ = last_keyframe_ = id;
  frames_since_keyframe_ = 0;
  return id;
}

void Tracker::ApplyCorrection(const Pose& T_new_old) {
  const Pose T_old_new = T_new_old.Inverse();
  last_.T_c_w = last_.T_c_w * T_old_new;
  current_.T_c_w = current_.T_c_w * T_old_new;
  for (Eigen::Vector3d& p : temporary_points_) p = T_new_old * p;
  velocity_w_ = T_new_old.rotation() * velocity_w_;
  if (reference_seen_) reference_seen_->second = reference_seen_->second * T_old_new;
}

void Tracker::MakeTemporaryPoints(const Map& map) {
  (void)map;
  temporary_points_.clear();
  const Pose T_w_c = current_.T_c_w.Inverse();
  int count = 0;
  for (const auto& [z, i] : ByDepth(current_.features)) {
    if (current_.points[i] == kNoId) {
      current_.points[i] = kTemporaryBase - static_cast<PointId>(temporary_points_.size());
      temporary_points_.push_back(T_w_c * Backproject(current_.features.keypoints[i], intrinsics_));
    }
    ++count;
    if (z > close_depth_m_ && count > kMinDepthPoints) break;
  }
}

void Tracker::SyncPlaces(const Map& map) {
  places_.Retain([&](KeyFrameId id) { return map.keyframe(id) != nullptr; });
  std::vector<Descriptor> descriptors;
  for (const auto& [id, kf] : map.keyframes()) {
    if (places_.Contains(id)) continue;
    descriptors.clear();
    for (size_t j = 0; j < kf.points.size(); ++j) {
      if (kf.points[j] != kNoId) descriptors.push_back(kf.features.descriptors[j]);
    }
    places_.Add(id, 0, descriptors);
  }
}

bool Tracker::Relocalise(const Map& map) {
  // Keyframes ranked by the place database (the frame's descriptors matched within
  // kDescriptorLow through LSH, votes weighted by rarity), then verified by PnP.
  const Features& f = current_.features;
  if (f.size() < 20) return false;
  SyncPlaces(map);
  PlaceQuery query;
  query.max_candidates = options_.relocalisation_candidates;
  // A handful of the frame's descriptors found in a keyframe, as LSH finds only a share of
  // the matches a full comparison would (the benchmark's top candidate holds ~45 % of them).
  query.min_votes = 5;
  const std::vector<PlaceCandidate> candidates = places_.Query(f.descriptors, query);

  const cv::Mat K =
      (cv::Mat_<double>(3, 3) << intrinsics_.fx, 0, intrinsics_.cx, 0, intrinsics_.fy, intrinsics_.cy, 0, 0, 1);
  for (const PlaceCandidate& candidate : candidates) {
    const KeyFrameId kf_id = candidate.keyframe;
    const KeyFrame& kf = *map.keyframe(kf_id);
    int n = 0;
    std::vector<PointId> matches = MatchByDescriptor(kf.features, kf.points, f, 0.75, &n);
    if (n < 15) continue;
    std::vector<cv::Point3d> object;
    std::vector<cv::Point2d> image;
    std::vector<int> index;
    for (int i = 0; i < static_cast<int>(matches.size()); ++i) {
      const MapPoint* p = matches[i] == kNoId ? nullptr : map.point(matches[i]);
      if (!p) continue;
      object.emplace_back(p->p_w.x(), p->p_w.y(), p->p_w.z());
      image.emplace_back(f.keypoints[i].uv_undistorted.x(), f.keypoints[i].uv_undistorted.y());
      index.push_back(i);
    }
    if (object.size() < 15) continue;
    cv::Mat rvec, tvec;
    std::vector<int> pnp_inliers;
    // OpenCV's RANSAC draws from a fixed-seed generator: deterministic.
    if (!cv::solvePnPRansac(object, image, K, cv::noArray(), rvec, tvec, false, 300, 4.0f, 0.99, pnp_inliers,
                            cv::SOLVEPNP_EPNP) ||
        pnp_inliers.size() < 10) {
      continue;
    }
    cv::Mat R_cv;
    cv::Rodrigues(rvec, R_cv);
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    cv::cv2eigen(R_cv, R);
    cv::cv2eigen(tvec, t);
    current_.T_c_w = Pose(R, t);
    std::fill(current_.points.begin(), current_.points.end(), kNoId);
    for (int j : pnp_inliers) current_.points[index[j]] = matches[index[j]];
    int inliers = OptimiseAndDropOutliers(map);
    if (inliers < 10) continue;
    if (inliers < options_.min_inliers_after_relocalisation) {
      // More of the keyframe's points, searched around their projections.
      std::vector<ProjectedPoint> points;
      std::set<PointId> have(current_.points.begin(), current_.points.end());
      for (int i = 0; i < static_cast<int>(kf.points.size()); ++i) {
        const PointId id = kf.points[i];
        if (id == kNoId || have.count(id)) continue;
        const MapPoint* p = map.point(id);
        if (!p) continue;
        ProjectedPoint pp;
        pp.id = id;
        pp.p_w = p->p_w;
        pp.descriptor = p->descriptor;
        pp.radius = 10.0 * pyramid_.scale[kf.features.keypoints[i].octave];
        points.push_back(pp);
      }
      ProjectionSearch search;
      search.check_orientation = true;
      SearchByProjection(f, current_.T_c_w, intrinsics_, points, search, &current_.points);
      inliers = OptimiseAndDropOutliers(map);
    }
    if (inliers >= options_.min_inliers_after_relocalisation) {
      reference_keyframe_ = kf_id;
      return true;
    }
  }
  return false;
}

}  // namespace bimslam::slam
