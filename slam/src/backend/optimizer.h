// The point map's optimisations: pose-only (tracking) and local bundle adjustment (mapping).
#pragma once

#include <map>
#include <set>
#include <vector>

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

struct PoseOptimization {
  Pose T_c_w;
  std::vector<bool> inlier;  // per observation
  int inliers = 0;
};

// Four rounds of ten Levenberg-Marquardt iterations; after each round every observation is
// classified by its chi-square (outliers sit out the next round but may return); the last two
// rounds drop the Huber kernel, as ORB-SLAM does.
PoseOptimization OptimizePose(const Pose& initial_T_c_w, const std::vector<PoseObservation>& observations,
                              const PinholeIntrinsics& intrinsics, const ScalePyramid& pyramid);

struct BundleProblem {
  std::map<KeyFrameId, Pose> T_c_w;  // every keyframe with observations below
  std::set<KeyFrameId> fixed;         // those held fixed
  std::map<PointId, Eigen::Vector3d> p_w;
  struct Observation {
    KeyFrameId keyframe;
    PointId point;
    Measurement measurement;
  };
  std::vector<Observation> observations;
};

struct BundleResult {
  std::map<KeyFrameId, Pose> T_c_w;  // the free keyframes
  std::map<PointId, Eigen::Vector3d> p_w;
  std::vector<bool> outlier;  // per observation, after the refinement
  bool usable = false;
};

struct BundleSettings {
  int robust_iterations = 5;
  int refine_iterations = 10;
  int threads = 1;
};

// Local BA: a robust pass, then outliers (chi-square, or behind the camera) removed and a
// refinement without the kernel.
BundleResult SolveBundle(const BundleProblem& problem, const PinholeIntrinsics& intrinsics,
                         const ScalePyramid& pyramid, const BundleSettings& settings);

}  // namespace bimslam::slam
