// The point map's optimisations: pose-only (tracking) and local bundle adjustment (mapping).
#pragma once

#include <map>
#include <set>
#include <vector>

#include "backend/plane_factor.h"
#include "backend/reprojection.h"
#include "bimslam/core/pose.h"
#include "bimslam/slam/features.h"
#include "bimslam/slam/map.h"

namespace bimslam::slam {

// A keypoint's measurement: undistorted pixel, virtual right u (negative: none), level.
struct Measurement {
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
  double u_right = -1.0;
  int octave = 0;
  static Measurement Of(const Keypoint& k) { return {k.uv_undistorted, k.u_right, k.octave}; }
};

struct PoseObservation {
  Eigen::Vector3d p_w;
  Measurement measurement;
};

// A detected plane matched to a map wall, held fixed while the frame's pose is optimised.
struct PlaneConstraint {
  PlaneObservation observation;
  Plane wall_w;
};

struct PoseOptimization {
  Pose T_c_w;
  std::vector<bool> inlier;  // per observation
  int inliers = 0;
  std::vector<bool> plane_inlier;  // per plane constraint
};

// Four rounds of ten Levenberg-Marquardt iterations; after each round every observation is
// classified by its chi-square (outliers sit out the next round but may return); the last two
// rounds drop the Huber kernel, as ORB-SLAM does.
PoseOptimization OptimizePose(const Pose& initial_T_c_w, const std::vector<PoseObservation>& observations,
                              const PinholeIntrinsics& intrinsics, const ScalePyramid& pyramid,
                              const std::vector<PlaneConstraint>& planes = {}, double plane_sigma_scale = 1.0);

struct BundleProblem {
  std::map<KeyFrameId, Pose> T_c_w;  // every keyframe with observations below
  std::set<KeyFrameId> fixed;        // those held fixed
  std::map<PointId, Eigen::Vector3d> p_w;
  struct Observation {
    KeyFrameId keyframe;
    PointId point;
    Measurement measurement;
  };
  std::vector<Observation> observations;
  // Walls (free) and their observations by the keyframes above.
  std::map<WallId, Plane> walls;
  struct WallObservation {
    KeyFrameId keyframe;
    WallId wall;
    PlaneObservation observation;
  };
  std::vector<WallObservation> wall_observations;
  // Matched walls' BIM faces in the map frame (fixed) with the factor's sqrt information.
  std::map<WallId, std::pair<Plane, double>> bim_targets;
  // Points held on walls (point-on-wall factors), each with its sigma in metres.
  struct PointOnWall {
    PointId point;
    WallId wall;
    double sigma;
  };
  std::vector<PointOnWall> points_on_walls;
  // Keyframes' measured up (UpResidual), for the free keyframes above.
  std::map<KeyFrameId, LevelUp> level_ups;
};

struct BundleResult {
  std::map<KeyFrameId, Pose> T_c_w;  // the free keyframes
  std::map<PointId, Eigen::Vector3d> p_w;
  std::vector<bool> outlier;  // per observation, after the refinement
  std::map<WallId, Plane> walls;
  bool usable = false;
  // The solution disowned most of the observations the starting estimate explained (see
  // SolveBundle); it is not usable.
  bool refused = false;
};

struct BundleSettings {
  int robust_iterations = 5;
  int refine_iterations = 10;
  int threads = 1;
  double wall_sigma_scale = 1.0;
  double wall_huber = 2.0;
  double bim_huber = 1.0;
};

// A map point two keyframes share, for the information it gives on their relative pose: its
// position and its measurement in each. Each measurement's information is scaled by its weight
// (1 / the number of relative-pose factors it takes part in, so that a measurement is counted
// once however many factors share it).
struct SharedPoint {
  Eigen::Vector3d p_w;
  Measurement in_i, in_j;
  double weight_i = 1.0, weight_j = 1.0;
};

// The information the shared points give on T_i_j = T_i_w T_j_w^-1, in the coordinates of
// RelativePoseResidual's error (translation in frame i, rotation vector): for each point, the
// Gauss-Newton information of its reprojection errors in both keyframes on (pose j, point) with
// pose i held, the point marginalised out. A point whose two views do not fix it (two
// measurements without depth and without parallax) gives nothing.
Eigen::Matrix<double, 6, 6> RelativePoseInformation(const Pose& T_i_w, const Pose& T_j_w,
                                                    const std::vector<SharedPoint>& points,
                                                    const PinholeIntrinsics& intrinsics, const ScalePyramid& pyramid);

// The structural optimisation: keyframe poses and walls, with every wall observation and a
// relative-pose factor between covisible keyframes (their current relative poses, with the
// information their shared points give, standing in for the point map), the oldest keyframe
// fixed.
struct StructureProblem {
  std::map<KeyFrameId, Pose> T_c_w;
  KeyFrameId fixed = kNoId;
  struct Edge {
    KeyFrameId i, j;
    Pose T_i_j;
    Eigen::Matrix<double, 6, 6> information;  // in RelativePoseResidual's error coordinates
  };
  std::vector<Edge> edges;
  std::map<WallId, Plane> walls;
  std::vector<BundleProblem::WallObservation> wall_observations;
  std::map<WallId, std::pair<Plane, double>> bim_targets;
  std::map<KeyFrameId, LevelUp> level_ups;  // keyframes' measured up (UpResidual)
};

struct StructureResult {
  std::map<KeyFrameId, Pose> T_c_w;
  std::map<WallId, Plane> walls;
  bool usable = false;
};

StructureResult SolveStructure(const StructureProblem& problem, const BundleSettings& settings, int iterations);

// Local BA: a robust pass, then outliers (chi-square, or behind the camera) removed and a
// refinement without the kernel. A solution under which fewer than half of the observations
// the starting estimate explained (within the chi-square gate) are still explained is refused
// (BundleResult::refused): least squares refines an estimate near its basin, and one that
// throws away most of its own evidence has been dragged into another (a keyframe pulled metres
// off by a wrong constraint, its points left behind), not refined.
BundleResult SolveBundle(const BundleProblem& problem, const PinholeIntrinsics& intrinsics, const ScalePyramid& pyramid,
                         const BundleSettings& settings);

}  // namespace bimslam::slam
