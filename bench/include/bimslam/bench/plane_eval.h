// Wall planes against the as-built truth of a simulated run (issue 7): per frame, whether the
// walls mode's plane detections are the wall faces in view (precision and recall against the
// pixel labels), and at the end how far the map's walls lie from the faces they show (angle and
// offset). Both use only what the scene really is: the as-built faces, never the plan.
//
// Detections (per frame, walls only; floors are not scored):
//   a detection is a true positive when its majority label (at least min_label_share of its
//   inliers' label votes) is an as-built wall face AND its plane agrees with that face's true
//   plane, carried into the camera frame with the ground-truth pose, within the tolerances of
//   DetectionTolerance at the detection's depth;
//   precision = true positives / detections;
//   recall    = faces in view that got a true positive / faces in view, where a face is in view
//               when at least min_face_pixels of its labelled pixels have a valid depth within
//               the detector's range.
// Both are summed over every frame of the run (micro averages: each detection and each
// face-in-view counts once).
//
// Map walls: a map wall whose accumulated votes give a majority face (same share) is compared
// with that face after the map has been moved into the ground-truth frame: the angle between the
// normals and the offset, the mean of the two point-to-plane distances (the map wall's seen
// centre to the face's plane, and the face's centroid to the map wall's plane). For parallel
// planes both are the separation; with an angle error each adds the angle times its own lever
// arm, and the mean treats the two walls alike. The statistics are given over every such wall and
// over the stable ones (seen often and long enough for the BIM alignment and matching to use
// them): a wrong detection that was not associated with its wall's map wall starts one of its
// own, which says more about the detector than about the map.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "bimslam/bench/eval.h"
#include "bimslam/core/plane.h"
#include "bimslam/core/pose.h"
#include "bimslam/core/rgbd_frame.h"
#include "bimslam/scenes/scene.h"
#include "bimslam/sim/d435i_profile.h"
#include "bimslam/slam/bim_prior.h"
#include "bimslam/slam/system.h"
#include "bimslam/slam/walls.h"

namespace bimslam::bench {

using WallFace = std::pair<size_t, int>;  // plan wall index, face +1 / -1

// One as-built wall face: the plane its triangles lie on with the outward normal (towards the
// side the face is seen from), their area-weighted centroid and their area.
struct AsBuiltFace {
  WallFace face{0, +1};
  Plane plane_w{Eigen::Vector3d::UnitX(), 0.0};
  Eigen::Vector3d centroid_w = Eigen::Vector3d::Zero();
  double area_m2 = 0.0;
};

// Every face of the scene's wall meshes (semantic wall, face +-1), in (wall, face) order. The
// normal's sign is taken from the planned wall's normal times the face (as-built walls turn by
// degrees, never by a right angle), so that triangle winding does not matter.
std::vector<AsBuiltFace> AsBuiltWallFaces(const scenes::Scene& scene);

// The wall face of a label-vote key (slam::PlaneObservation::votes: wall index * 2 + (face > 0));
// nullopt for the keys of pixels that show no wall face (negative).
std::optional<WallFace> WallFaceOfVoteKey(std::int64_t key);
// What a negative key's pixels are: the detector votes -2 - semantic class for them. "wall_edge"
// for a wall's ends, tops and reveals (class wall, no face), else the class name (furniture,
// clutter, stud, ...); "unknown" for keys that are no such thing.
std::string NonFaceLabelOfVoteKey(std::int64_t key);

// When a detected plane agrees with a true face. The detector's own notion of "on the plane" is
// a band of band_sigmas depth sigmas at the point's depth; with the sensor's depth noise
// sigma_z = k z^2 (DESIGN.md: k = subpixel sigma / (f b)), a detection agrees in offset when the
// true face passes within that band of the detection's centroid, and in angle when, over the
// lever arm of half the smallest wall the detector accepts, the two planes part by no more than
// the same band; the angle is capped where the map would no longer associate the detection with
// the face's wall.
struct DetectionTolerance {
  double noise_per_m = 0.08 / (424.0 * 0.05);  // k, the D435i at 848x480
  double band_sigmas = 3.0;
  double min_offset_m = 0.01;    // the detector's min_inlier_band_m
  double lever_arm_m = 0.2;      // half of min(min_length_m, min_height_m)
  double max_angle_deg = 8.0;    // the walls' associate_angle_deg
  double min_label_share = 0.5;  // of a detection's votes, for its majority label
  // A face is in view with at least this many labelled pixels of valid depth up to max_depth_m:
  // the smallest region the detector can fit alone, min_points samples at sample_stride.
  size_t min_face_pixels = 600;
  double max_depth_m = 6.0;  // the detector's max_depth_m
  std::vector<std::string> Validate() const;

  double OffsetAt(double z) const;    // m, at depth z (m)
  double AngleDegAt(double z) const;  // deg, at depth z

  // From the simulated sensor's depth imager and the SLAM's wall options.
  static DetectionTolerance For(const sim::DepthImagerProfile& depth, const slam::WallsOptions& walls);
};

// What the labels say one frame shows: per as-built wall face, the pixels labelled with it that
// have a valid depth up to max_depth_m.
struct FrameWallTruth {
  std::int64_t t_ns = 0;
  Pose T_w_c;  // ground truth of the camera the labels and depth belong to
  std::map<WallFace, size_t> face_pixels;
};
FrameWallTruth CountWallFacePixels(const RgbdFrame& frame, const Pose& T_w_c, double max_depth_m);

enum class DetectionOutcomeKind {
  kTruePositive,
  kNotAWall,    // no majority, or the majority shows no wall face (clutter, furniture, edges)
  kWrongPlane,  // the majority is a wall face, the plane is not within the tolerances
};
const char* ToString(DetectionOutcomeKind kind);

struct DetectionOutcome {
  std::int64_t t_ns = 0;
  std::optional<WallFace> face;  // the majority face, when there is one
  // Why a detection is not a wall: "mixed" (its most common label is a wall face, with less than
  // min_label_share), a NonFaceLabelOfVoteKey name (most of it is on that), "unlabelled".
  std::string not_a_wall_label;
  double label_share = 0.0;
  double depth_m = 0.0;                       // the detection centroid's z
  std::optional<double> angle_deg, offset_m;  // against the majority face, when there is one
  double angle_tolerance_deg = 0.0, offset_tolerance_m = 0.0;
  DetectionOutcomeKind kind = DetectionOutcomeKind::kNotAWall;
};

struct WallDetectionResult {
  size_t frames = 0, detections = 0, true_positives = 0;
  size_t not_a_wall = 0, wrong_plane = 0;             // the false positives by cause
  std::map<std::string, size_t> not_a_wall_by_label;  // DetectionOutcome::not_a_wall_label
  size_t faces_in_view = 0, faces_found = 0;
  std::optional<double> precision;         // nullopt without detections
  std::optional<double> recall;            // nullopt without faces in view
  std::vector<DetectionOutcome> outcomes;  // every detection, in order
};

class WallDetectionScorer {
 public:
  WallDetectionScorer(std::vector<AsBuiltFace> faces, const DetectionTolerance& tolerance);
  // One frame: the detections (floors are skipped) against what the labels say is in view.
  void AddFrame(const FrameWallTruth& truth, const std::vector<slam::DetectedPlane>& detections);
  const WallDetectionResult& result() const { return result_; }

 private:
  std::map<WallFace, AsBuiltFace> faces_;
  DetectionTolerance tolerance_;
  WallDetectionResult result_;
};

struct MapWallPlaneError {
  std::int64_t map_wall = -1;
  WallFace face{0, +1};
  // The wall's accumulated votes (slam::MapWall::votes): what its observations were on, e.g. a
  // share of furniture in a wall's votes is furniture fronts that were associated with it.
  std::map<std::int64_t, int> votes;
  double label_share = 0.0;
  int observations = 0;
  double length_m = 0.0;
  bool stable = false;  // seen often and long enough to be aligned and matched (slam::IsStable)
  double angle_deg = 0.0, offset_m = 0.0;
};

// A map wall without a majority face: what it is on instead (as DetectionOutcome::not_a_wall_label).
struct UnlabelledMapWall {
  std::int64_t map_wall = -1;
  std::string label;
  int observations = 0;
  double length_m = 0.0;
  bool stable = false;
  std::map<std::int64_t, int> votes;
};

struct MapWallPlaneErrors {
  size_t walls = 0;                                   // map walls (floors left out)
  size_t unlabelled = 0;                              // of them, without a majority as-built face
  std::map<std::string, size_t> unlabelled_by_label;  // as DetectionOutcome::not_a_wall_label
  std::vector<UnlabelledMapWall> unlabelled_walls;
  std::vector<MapWallPlaneError> scored;  // the others, in map order
  ErrorStats angle_deg, offset_m;         // over `scored` (count 0 when none)
  // Over the stable ones only: a wall made of one wrong detection is a map wall too (it was not
  // associated with the right one because its plane is off), but nothing aligns or matches it.
  ErrorStats stable_angle_deg, stable_offset_m;
};

// T_world_map moves the map (walls in the SLAM's frame, z up) into the scene's frame;
// `stability` says which walls are stable (its min_observations and min_length_m).
MapWallPlaneErrors ScoreMapWallPlanes(const std::vector<slam::MapWall>& walls, const Pose& T_world_map,
                                      const std::vector<AsBuiltFace>& faces, const slam::BimOptions& stability = {},
                                      double min_label_share = 0.5);

}  // namespace bimslam::bench
