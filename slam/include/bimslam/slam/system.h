// The SLAM core's entry point: RGB-D frames in, poses, keyframes and the map out.
//
// System runs tracking in the caller's thread and local mapping either inline after each new
// keyframe (deterministic: the same frames give bit-identical results) or in a thread of its
// own (real time: tracking never waits for a bundle adjustment).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "bimslam/core/camera_model.h"
#include "bimslam/core/pose.h"
#include "bimslam/core/rgbd_frame.h"
#include "bimslam/slam/options.h"
#include "bimslam/slam/track_status.h"
#include "bimslam/slam/walls.h"
#include "bimslam/slam/bim_prior.h"
#include "bimslam/bim/model.h"

namespace bimslam::slam {

// Where the map's up came from (SystemOptions::gravity): given (SetInitialPose), the
// accelerometer (the mean specific force of the frames' IMU samples before the map started),
// the accelerometer refined by level surfaces (the floor or a table in view near it), level
// surfaces alone (without IMU samples: the floor or a table in the depth before the map
// started), or upright (none of them: the camera taken as held level).
enum class UpSource { kGiven, kAccelerometer, kAccelerometerAndLevelSurfaces, kLevelSurfaces, kUpright };
template <>
struct EnumNames<UpSource> {
  static constexpr std::array<std::pair<UpSource, const char*>, 5> kValues{
      {{UpSource::kGiven, "given"},
       {UpSource::kAccelerometer, "accelerometer"},
       {UpSource::kAccelerometerAndLevelSurfaces, "accelerometer + level surfaces"},
       {UpSource::kLevelSurfaces, "level surfaces"},
       {UpSource::kUpright, "upright"}}};
};

// A wall or floor plane as one frame detected it, for scoring against ground truth (walls mode):
// the plane and its inliers' centroid in the camera frame, and the ground-truth surface most of
// its inlier pixels show. The label is copied out of PlaneObservation::votes for evaluation only;
// nothing in the SLAM reads it.
struct DetectedPlane {
  Plane plane_c{Eigen::Vector3d::UnitX(), 0.0};
  Eigen::Vector3d centroid_c = Eigen::Vector3d::Zero();
  bool floor = false;
  // The most common key of the observation's votes (nullopt when the frame had no labels) and
  // its share of all the votes.
  std::optional<std::int64_t> label;
  double label_share = 0.0;
};

// The report's copy of a detection: its plane, centroid and majority label (ties go to the lower
// key, so that the report is deterministic).
DetectedPlane ReportedPlane(const PlaneObservation& observation);

struct FrameReport {
  std::int64_t t_ns = 0;
  TrackStatus status = TrackStatus::kNotInitialised;
  Pose T_w_c;  // the estimate at this frame (the last good one while lost)
  int keypoints = 0;
  int inliers = 0;        // map points matched after pose optimisation
  int planes = 0;         // walls and floor detected (walls mode)
  int plane_inliers = 0;  // of them, matched to map walls and kept by the pose optimisation
  bool keyframe = false;
  double extract_ms = 0.0, track_ms = 0.0;
  std::vector<DetectedPlane> detected_planes;  // the `planes` above, as detected (walls mode)
};

struct FramePose {
  std::int64_t t_ns = 0;
  Pose T_w_c;
  TrackStatus status = TrackStatus::kNotInitialised;
  // The map it is in at the end: 0 the first, -1 before any; a map merged into a later one
  // (LoopOptions::merge_maps) gives its frames and keyframes that map's index.
  int map = -1;
};

struct Timings {
  double extract_ms_mean = 0.0, track_ms_mean = 0.0;     // per frame (track includes extract)
  double local_ba_ms_mean = 0.0, mapping_ms_mean = 0.0;  // per keyframe
  int local_ba_calls = 0;
  int local_ba_refused = 0;  // local BAs whose solution was refused (the map kept; SolveBundle)
  double segment_ms_mean = 0.0, detect_ms_mean = 0.0;  // per frame (walls mode)
  double structure_ms_mean = 0.0;                      // per structural optimisation
  int structure_calls = 0;
  double wall_seconds = 0.0;  // from the first Track to Finish
};

// The bim mode's outcome: the alignment, the matches, and what they cost.
struct BimReport {
  bool aligned = false;  // accepted and confirmed by the next walls
  AlignmentResult alignment;
  int rejected_alignments = 0;
  int carried_over = 0;                 // alignments carried over to a new map (BimOptions::carry_over)
  int aligned_near_prior = 0;           // alignments found near the earlier maps' (BimOptions::align_near_prior)
  int refined = 0;                      // confirmed alignments refined by their walls (BimOptions::refine)
  int relabelled = 0;                   // matches moved to a face on their plane (BimOptions::relabel_coplanar)
  int yielded = 0;                      // matches given up by walls standing before the wall that took their face
  int maps_placed = 0;                  // maps moved into the first map's frame by the BIM (BimOptions::merge_maps)
  std::vector<std::string> rejections;  // each rejected alignment in words
  std::vector<WallMatch> matches;
  // Matches revoked after optimisations left their walls off their faces
  // (BimOptions::revoke_angle_deg), each with that angle in degrees; not among `matches`.
  std::vector<std::pair<WallMatch, double>> revoked;
  // The final map's floor walls held by the BIM's floor level (BimOptions::floor).
  std::vector<WallId> floor_walls;
  // Per map (FramePose::map), its alignment T_map_bim if confirmed when the map ended (the last
  // map: at Finish), nullopt if not. A match's wall is placed in the BIM frame by its own map's;
  // a match of a map never confirmed (made while the alignment was being validated) by none.
  std::vector<std::optional<Pose>> map_alignments;
  double align_ms_mean = 0.0, match_ms_mean = 0.0;
  int align_calls = 0, match_calls = 0;
  // Moving matches to the face on their plane their walls were seen on most, per BIM update
  // (one per keyframe the mapper processes).
  double relabel_ms_mean = 0.0;
  int relabel_calls = 0;
};

// A loop the loop closer accepted and corrected (LoopOptions): the keyframe that recognised an
// older place, that place's keyframe, and their relative pose as the 3-D check measured it.
struct LoopRecord {
  std::int64_t t_ns = 0;       // the current keyframe's time
  std::int64_t loop_t_ns = 0;  // the older keyframe's
  Pose T_loop_current;         // T_loop_w T_current_w^-1, measured
  int inliers = 0;
  double correction_m = 0.0, correction_deg = 0.0;  // how far the loop moved the current keyframe
  // A merge (LoopOptions::merge_maps): the older map the current one recognised and absorbed
  // (FramePose::map), and the correction is how far that map moved into the current one's frame.
  int merged_map = -1;
};

struct LoopReport {
  // Keyframes with a candidate consistent over LoopOptions::consistency keyframes (detected),
  // of them with one that passed the geometric check (verified), and of those, loops whose
  // correction looked like drift and was applied (accepted).
  int detected = 0, verified = 0, accepted = 0;
  int queries = 0;                  // keyframes looked up
  double query_ms_mean = 0.0;       // per keyframe: query, consistency and geometric checks
  double pose_graph_ms_mean = 0.0;  // per accepted loop: the pose graph's solve
  double correction_ms_mean = 0.0;  // per accepted loop: graph, solve, moving the map, fusion
  int points_fused = 0;
  std::vector<LoopRecord> loops;
  // Verified loops refused by the drift bound (LoopOptions::max_drift_ratio): a look-alike
  // place's, or drift beyond the bound.
  std::vector<LoopRecord> refused;
  // Merges (LoopOptions::merge_maps): keyframes with a consistent candidate in an older map,
  // of them those verified by the geometric check, and the merges made; `merges` the records,
  // `refused_merges` the verified ones the drift bound refused.
  int merge_detected = 0, merge_verified = 0;
  std::vector<LoopRecord> merges;
  std::vector<LoopRecord> refused_merges;
};

struct Result {
  // Every frame, in its map's final estimate (refined by the bundle adjustments since), in that
  // map's frame: each map starts in the frame the one before ended in, a map merged into a later
  // one is in that one's, or (the bim mode, BimOptions::merge_maps) all are in the first map's
  // frame as the BIM places them.
  std::vector<FramePose> frames;
  std::vector<FramePose> keyframes;
  std::vector<Eigen::Vector3d> map_points_w;
  std::vector<int> point_maps;   // the map each of `map_points_w` was in (as FramePose::map)
  std::vector<MapWall> walls;    // walls mode: the map's walls and floor
  std::vector<int> wall_maps;    // the map each of `walls` was in (as FramePose::map)
  std::optional<BimReport> bim;  // bim mode
  LoopReport loops;              // loop closure (LoopOptions::enabled)
  int maps = 0;                  // 1 + new maps started after losses
  int maps_at_end = 0;           // maps less those merged into later ones (LoopOptions::merge_maps)
  // Per map (FramePose::map): how far its first camera may be from where it started the map in
  // the one before's frame (KeyFrame::start_reach_m): 0 for the first map, infinite after a
  // loss the gyro did not carry.
  std::vector<double> map_reach_m;
  UpSource gravity = UpSource::kUpright;  // where the map's up came from
  Timings timings;
};

// T_bim_map for the frame of map `map` (FramePose::map): its own confirmed alignment's inverse.
// A map never confirmed is in the frame its predecessor ended in (a new map starts at the old
// one's last pose, in its frame), so all maps share one frame up to the drift between them;
// such a map takes the nearest confirmed map's alignment (the earlier on a tie), unless
// `own_only`. nullopt when that leaves none.
std::optional<Pose> BimFrameOfMap(const BimReport& bim, int map, bool own_only);

// Places every map of a bim-mode result in the first map's frame by the BIM (BimOptions::
// merge_maps): map k moves by T_0_k = BimFrameOfMap(0)^-1 * BimFrameOfMap(k) (both with
// own_only false), its frames, keyframes, points, walls and alignment alike, so that every
// confirmed alignment becomes the one T_map_bim. Maps that share the first map's placement do
// not move. Returns how many moved; 0 (and nothing changed) without a confirmed map.
int PlaceMapsByBim(Result* result);

// The map of result.walls[i] (0 when the result does not say).
inline int MapOfWall(const Result& result, size_t i) { return i < result.wall_maps.size() ? result.wall_maps[i] : 0; }

// The camera pose at the origin whose attitude has `up_c` (camera frame) as the world's z, and
// the camera's forward direction, made horizontal, as the world's x.
Pose UprightPose(const Eigen::Vector3d& up_c);

class System {
 public:
  // Throws std::invalid_argument for invalid options or camera.
  System(const SystemOptions& options, const CameraModel& camera);
  ~System();
  System(const System&) = delete;
  System& operator=(const System&) = delete;

  // Tracks one frame. Frames must come in increasing time (std::invalid_argument otherwise) and
  // at the camera's size; the first map starts at the origin, upright or with the up found
  // (SystemOptions::gravity), or at `T_w_c0`. Frames that bring IMU samples before the first
  // map wait (kNotInitialised) until the accelerometer's window is covered.
  FrameReport Track(const RgbdFrame& frame);
  // The first camera pose (before the first Track); its attitude is the map's up. Without it
  // up comes from the accelerometer and the level surfaces in view (SystemOptions::gravity).
  void SetInitialPose(const Pose& T_w_c0);
  // The bim mode's prior (the as-planned walls, possibly perturbed); before the first Track.
  void SetBimPrior(const bim::Model& prior);

  // Waits for the mapping to finish its queue and returns everything.
  Result Finish();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bimslam::slam
