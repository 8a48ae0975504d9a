// Frame-to-map tracking: motion model, reference keyframe and local-map search, pose-only
// optimisation, keyframe decisions, relocalisation and new maps after loss. Works on the Map
// the caller has locked (see map.h).
#pragma once

#include <optional>
#include <set>
#include <vector>

#include "backend/optimizer.h"
#include "backend/reprojection.h"
#include "frontend/gyro.h"
#include "loop/keyframe_database.h"
#include "bimslam/core/camera_model.h"
#include "bimslam/slam/map.h"
#include "bimslam/slam/options.h"
#include "bimslam/slam/track_status.h"

namespace bimslam::slam {

struct Frame {
  std::int64_t t_ns = 0;
  Features features;
  Pose T_c_w;
  std::vector<PointId> points;  // per keypoint; map points, or kTemporary ids (see below)
  std::vector<bool> outlier;
  std::vector<PlaneObservation> planes;  // detected walls and floor (walls mode)
  std::vector<ImuSample> imu;            // since the previous frame (RgbdFrame::imu)
};

struct TrackOutcome {
  TrackStatus status = TrackStatus::kNotInitialised;
  Pose T_c_w;
  int inliers = 0;
  KeyFrameId reference_keyframe = kNoId;
  KeyFrameId new_keyframe = kNoId;  // made at this frame, for the mapper
  bool map_reset = false;           // the map was cleared before this frame (a new map)
};

class Tracker {
 public:
  Tracker(const TrackerOptions& options, const WallsOptions& walls, const CameraModel& camera,
          const ScalePyramid& pyramid);

  void SetInitialPose(const Pose& T_w_c0) { initial_T_c_w_ = T_w_c0.Inverse(); }
  // mapping_idle: the mapper has nothing queued (it gates keyframes as in ORB-SLAM).
  TrackOutcome Track(Frame frame, Map& map, bool mapping_idle);
  // Lost for longer than relocalisation may take: the caller should save what it needs of the
  // map, clear it, and call StartNewMap, which starts a map at the last known pose.
  bool WantsNewMap() const;
  TrackOutcome StartNewMap(Map& map);
  // After Track returned kLost: the frame's motion from the last frame with a pose, measured by
  // RGB-D odometry, carries the pose on (kDeadReckoned) until the features find the map again.
  // Only valid when the last frame had a pose (see CanDeadReckon).
  TrackOutcome DeadReckon(const Pose& T_current_last);
  // Whether a dead-reckoning step agrees with the gyro and the last velocity (always, without
  // a gyro): an ICP solve that slid along a corridor or turned where the gyro did not is refused.
  bool AgreesWithPropagation(const Pose& T_current_last) const;
  // The last frame had a pose (tracked or dead-reckoned), and dead reckoning has not run too long.
  bool CanDeadReckon() const;
  // The motion expected from the last frame to this one: the last velocity, its rotation
  // replaced by the gyro's where the frames carry IMU samples (identity when unknown).
  Pose PredictedMotion() const;
  // The current frame's pose carried on from the last frame with a pose by the gyro's rotation
  // and the last velocity (ImuOptions); nullopt without a gyro.
  std::optional<Pose> PropagatedPose() const;

  const PinholeIntrinsics& intrinsics() const { return intrinsics_; }
  // The last tracked pose (the prediction for the next frame's plane detection).
  const Pose& last_T_c_w() const { return last_.T_c_w; }
  // The pose the next frame is expected near: the last one, or the start pose before a map.
  const Pose& ExpectedPose() const { return state_ == State::kNoMap ? initial_T_c_w_ : last_.T_c_w; }
  int plane_inliers() const { return plane_inliers_; }
  KeyFrameId reference_keyframe() const { return reference_keyframe_; }
  // The map moved under the tracker (a loop correction): T_new_old, the correction of the
  // reference keyframe, carries the last pose, the visual-odometry points and the velocity.
  void ApplyCorrection(const Pose& T_new_old);
  // Whatever else moved the reference keyframe since the last pose was estimated (local BA,
  // the structural optimisation) moves the last pose with it, as ApplyCorrection does. Track
  // calls it first; callers that read ExpectedPose before Track call it before that.
  void FollowMap(const Map& map);

 private:
  // Track's work on the frame, once the last pose has followed the map.
  TrackOutcome TrackFrame(Frame frame, Map& map, bool mapping_idle);
  enum class State { kNoMap, kOk, kDeadReckoning, kLost };

  bool Initialise(Map& map, TrackOutcome* out);
  // A keyframe at the current pose with a point for every keypoint with depth (a map's first,
  // or a reanchoring one); false when too few keypoints have depth.
  bool StartKeyFrameHere(Map& map, int min_keypoints, TrackOutcome* out);
  // After a loss or dead reckoning, where the features find nothing of the map: a keyframe at
  // the current pose in the same map, linked to the last keyframe (kReanchored); nullptr when
  // too few keypoints have depth.
  KeyFrame* Reanchor(Map& map, TrackOutcome* out);
  // How far the camera may be from the pose propagated over the gap since the last pose
  // (KeyFrame::start_reach_m of a new map's first keyframe); infinite without the gyro.
  double Reach() const;
  // How far the camera may be from its gyro-propagated centre (PropagatedPose): a change of
  // walking speed while the velocity is extrapolated, the full handheld speed after that.
  double PropagationUncertaintyM() const;
  // radius_px: the search window at the finest level, for the prediction's uncertainty. On
  // failure the pose is left at the prediction, not where an optimisation on a handful of
  // matches, or on walls alone (which leave the height free), may have pulled it: a caller
  // may start a keyframe there.
  bool TrackFromPrediction(Map& map, double radius_px = 20.0);
  // Seconds from the last frame with a pose to the current one.
  double SecondsSinceLastPose() const { return (current_.t_ns - last_.t_ns) * 1e-9; }
  // The gyro carries the pose (PropagatedPose) and the loss is short enough to search the map
  // around it (ImuOptions::max_lost_s).
  bool GyroSearching() const { return PropagatedPose() && SecondsSinceLastPose() <= options_.imu.max_lost_s; }
  // The camera centre's velocity from the last frame with a pose to this one (tracked or
  // dead-reckoned), smoothed; reset when frames were missed.
  void NoteMotion();
  // The relocalised pose is within a handheld move of the last pose (or the loss is long).
  bool PlausibleAfterLoss() const;
  bool TrackWithMotionModel(const Map& map);
  bool TrackReferenceKeyFrame(const Map& map);
  bool TrackLocalMap(Map& map);
  bool Relocalise(const Map& map);
  // The place database follows the map: keyframes the map no longer holds (culled, or the map
  // archived) leave it; new ones enter with the descriptors of their features that have points.
  void SyncPlaces(const Map& map);
  int OptimiseAndDropOutliers(const Map& map);
  bool NeedKeyFrame(const Map& map, bool mapping_idle) const;
  std::vector<PlaneConstraint> PlaneConstraints(const Map& map) const;
  KeyFrameId MakeKeyFrame(Map& map);
  void MakeTemporaryPoints(const Map& map);
  const Eigen::Vector3d* PointPosition(const Map& map, PointId id) const;
  int CloseDepthKeypoints(bool tracked) const;

  TrackerOptions options_;
  WallsOptions walls_;
  CameraModel camera_;
  ScalePyramid pyramid_;
  PinholeIntrinsics intrinsics_;
  double close_depth_m_;

  State state_ = State::kNoMap;
  bool new_map_pending_ = false;  // kNoMap after a loss: the frames are lost until a map starts
  Frame current_, last_;
  std::optional<Pose> velocity_;  // T_c(k)_c(k-1)
  Pose initial_T_c_w_;
  KeyFrameId reference_keyframe_ = kNoId;
  KeyFrameId last_keyframe_ = kNoId;
  // The reference keyframe and its pose when the last pose was estimated. The mapper moves
  // keyframes between frames (local BA, the structural optimisation, loop corrections); the
  // last pose is relative to the map around it, so it follows its reference keyframe's move
  // (FollowMap) before the next frame is predicted from it.
  std::optional<std::pair<KeyFrameId, Pose>> reference_seen_;
  int frames_since_keyframe_ = 0;
  int frames_since_relocalisation_ = 1 << 20;
  int lost_frames_ = 0;
  int dead_reckoned_frames_ = 0;  // in a row, up to now
  // The frame before the one being tracked had a pose (tracked or dead-reckoned): the
  // odometry's previous frame is then last_.
  bool previous_had_pose_ = false;
  int inliers_ = 0;
  int plane_inliers_ = 0;
  std::vector<KeyFrameId> local_keyframes_;
  GyroIntegrator gyro_;
  std::optional<Eigen::Matrix3d> gyro_step_;              // R_prev_cur of the current frame
  std::optional<Eigen::Matrix3d> R_last_cur_;             // the gyro's rotation from last_ to the current frame
  Eigen::Vector3d velocity_w_ = Eigen::Vector3d::Zero();  // the camera centre's, m/s
  // Points from the last frame's depth that are not in the map, for the motion model only
  // (ORB-SLAM's visual-odometry points); ids kTemporaryBase - index.
  std::vector<Eigen::Vector3d> temporary_points_;
  // The current map's keyframes for Relocalise.
  KeyFrameDatabase places_;
};

inline constexpr PointId kTemporaryBase = -2;
inline bool IsTemporary(PointId id) { return id <= kTemporaryBase; }

}  // namespace bimslam::slam
