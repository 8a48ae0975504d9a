// The map: keyframes with their features and poses, map points with their observations, and
// the covisibility graph between keyframes. Elements refer to each other by id, never by
// pointer, and live in ordered containers so that every traversal is deterministic.
//
// Locking contract: Map is a plain data structure and not thread-safe. slam::System owns the
// one Map and the one mutex guarding it; the tracker and the local mapper touch the map only
// while holding that mutex (the local BA copies its window out, solves unlocked, and writes
// back under the lock). Nothing else gets a reference to the map.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <optional>
#include <vector>

#include "bimslam/core/pose.h"
#include "bimslam/slam/features.h"
#include "bimslam/slam/walls.h"

namespace bimslam::slam {

using KeyFrameId = std::int64_t;
using PointId = std::int64_t;
inline constexpr std::int64_t kNoId = -1;

struct MapPoint {
  PointId id = kNoId;
  Eigen::Vector3d p_w = Eigen::Vector3d::Zero();
  Descriptor descriptor{};                                      // the observation most like the others
  Eigen::Vector3d view_direction_w = Eigen::Vector3d::UnitZ();  // mean, unit
  double min_distance = 0.0, max_distance = 0.0;                // where its scale lets it be matched
  std::map<KeyFrameId, int> observations;                       // keyframe -> feature index
  KeyFrameId reference_keyframe = kNoId;
  KeyFrameId first_keyframe = kNoId;
  int visible = 1;  // frames in which it was predicted in view
  int found = 1;    // frames in which it was matched
  double FoundRatio() const { return static_cast<double>(found) / visible; }
  // Pyramid level at which it should appear from `distance` metres.
  int PredictLevel(double distance, const ScalePyramid& pyramid) const;
};

// A keyframe's up, measured in its own frame: the mean normal of the level surfaces in its
// depth (UpFromLevelSurfaces), and the standard deviation of that direction per axis.
struct LevelUp {
  Eigen::Vector3d up_c = Eigen::Vector3d::UnitZ();
  double sigma_rad = 0.0;
};

struct KeyFrame {
  KeyFrameId id = kNoId;
  std::int64_t t_ns = 0;
  Pose T_c_w;
  Features features;
  std::vector<PointId> points;             // per feature; kNoId where none
  std::map<KeyFrameId, int> covisibility;  // keyframe -> shared points (>= 15, or the best one)
  KeyFrameId parent = kNoId;               // the keyframe it was most covisible with when made
  // Frames dead-reckoned on the depth between the parent and this keyframe (0: tracked in the
  // map); the structural optimisation holds such a link more loosely.
  int dead_reckoned_frames = 0;
  // Started after a loss at the pose the gyro carried the camera to (0: not): the translation's
  // uncertainty across the gap, in metres, for the structural optimisation's link to the parent
  // (with dead_reckoned_frames the frames dead-reckoned before the loss).
  double propagated_sigma_m = 0.0;
  // Started across such a gap: the keyframe before it (its id) and the motion measured across
  // the gap, T_this_that, as it was when this keyframe was made. The structural optimisation
  // holds the link to what was measured (LinkMeasurement), not to whatever relative pose the
  // optimisations before it left: a pull too weak to bend the link in one optimisation would
  // otherwise add up over many (metres of height in an office, 0.2 m a call).
  std::optional<std::pair<KeyFrameId, Pose>> gap_link;
  // The first keyframe of a map started after a loss: how far (m) the camera may be from where
  // the new map put it in the old map's frame, the tracker's propagation bound over the gap;
  // infinite without a gyro (the new map is then turned against the old one by whatever the
  // camera turned). 0 on the first map's.
  double start_reach_m = 0.0;
  // The level surfaces' up seen from here (GravityOptions::level_keyframes), held by the
  // optimisations against the map's up; nullopt where none was in view or the option is off.
  std::optional<LevelUp> level_up;
  // Walls and floor seen from here, with the map wall each was associated with.
  std::vector<std::pair<WallId, PlaneObservation>> walls;
  Eigen::Vector3d Centre() const { return T_c_w.Inverse().translation(); }
};

class Map {
 public:
  explicit Map(const ScalePyramid& pyramid) : pyramid_(pyramid) {}

  const ScalePyramid& pyramid() const { return pyramid_; }
  const std::map<KeyFrameId, KeyFrame>& keyframes() const { return keyframes_; }
  const std::map<PointId, MapPoint>& points() const { return points_; }
  const std::map<WallId, MapWall>& walls() const { return walls_; }
  std::map<WallId, MapWall>& walls() { return walls_; }
  WallId NextWallId() { return next_wall_id_++; }

  KeyFrame& AddKeyFrame(std::int64_t t_ns, const Pose& T_c_w, Features features);
  // A point seen by feature `feature` of keyframe `kf`.
  PointId AddPoint(const Eigen::Vector3d& p_w, KeyFrameId kf, int feature);
  void AddObservation(PointId point, KeyFrameId kf, int feature);
  void EraseObservation(PointId point, KeyFrameId kf);
  void ErasePoint(PointId point);
  // Removes the keyframe and its observations (its points keep their others). Its pose relative
  // to its parent (without one, to the keyframe sharing most points with it) is kept, so that
  // frames tracked against it still have a pose, and move with the map.
  void EraseKeyFrame(KeyFrameId kf);
  // T_kf_w of a keyframe, also of an erased one (through its parents); nullopt for an unknown id.
  std::optional<Pose> KeyFramePose(KeyFrameId kf) const;
  // Moves every observation of `from` to `to` (where the keyframe has none yet) and erases `from`.
  void ReplacePoint(PointId from, PointId to);

  // Recomputes the point's descriptor, view direction and distance range from its observations.
  void UpdatePointDescription(PointId point);
  // Recomputes the keyframe's covisibility edges (both ways) from its points.
  void UpdateCovisibility(KeyFrameId kf);
  // Observations of a point, those with depth counting twice (they constrain it as a stereo
  // pair would), as ORB-SLAM counts them.
  int ObservationWeight(const MapPoint& p) const;
  // Points of the keyframe with at least this observation weight.
  int TrackedPoints(KeyFrameId kf, int min_weight) const;
  // The keyframe's n most covisible keyframes, heaviest first (ties by id).
  std::vector<KeyFrameId> BestCovisible(KeyFrameId kf, int n) const;

  KeyFrame* keyframe(KeyFrameId id);
  const KeyFrame* keyframe(KeyFrameId id) const;
  MapPoint* point(PointId id);
  const MapPoint* point(PointId id) const;

  // Empties the map. Ids keep counting, so that a map started afterwards never reuses one
  // and an older map's contents can later be absorbed into it.
  void Clear();
  // Takes over every keyframe, point and wall of `other` (a map archived from this one, so its
  // ids are all distinct from this map's), moved into this map's frame by T_this_other
  // (p_this = T_this_other p_other). Observations, covisibility and parents come along as they
  // are; no link to this map's keyframes is made here.
  void Absorb(Map&& other, const Pose& T_this_other);

 private:
  ScalePyramid pyramid_;
  std::map<KeyFrameId, KeyFrame> keyframes_;
  std::map<PointId, MapPoint> points_;
  struct Erased {
    KeyFrameId parent;  // where its chain goes on (see EraseKeyFrame); kNoId: T_kf_parent is T_kf_w
    Pose T_kf_parent;
  };
  std::map<KeyFrameId, Erased> erased_;
  KeyFrameId next_keyframe_id_ = 0;
  PointId next_point_id_ = 0;
  std::map<WallId, MapWall> walls_;
  WallId next_wall_id_ = 0;
};

}  // namespace bimslam::slam
