// The pose graph a loop closure optimises: keyframe poses linked by measured relative poses,
// the odometry along the walk (spanning tree), strong covisibility and the verified loops.
// Poses on SE(3) (unit quaternion with Ceres' EigenQuaternionManifold, plus translation, as
// the other optimisations here); each edge is a RelativePoseResidual, its error the
// translation in frame i and the rotation vector, weighted by the edge's information. One
// keyframe is held fixed (the gauge), by default the first.
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "bimslam/core/pose.h"
#include "bimslam/slam/map.h"

namespace bimslam::slam {

struct PoseGraphEdge {
  enum class Kind { kOdometry, kCovisibility, kLoop };
  KeyFrameId i = kNoId, j = kNoId;
  Pose T_i_j;  // measured T_i_w T_j_w^-1
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Identity();
  Kind kind = Kind::kOdometry;
};

struct PoseGraphProblem {
  std::map<KeyFrameId, Pose> T_c_w;  // the initial estimates
  std::vector<PoseGraphEdge> edges;
  KeyFrameId fixed = kNoId;  // kNoId: the lowest id
  // Keyframes' measured up (UpResidual), so that a correction keeps the map level.
  std::map<KeyFrameId, LevelUp> level_ups;
};

struct PoseGraphSettings {
  int iterations = 50;
  int threads = 1;
  // Huber kernel on loop edges, in units of their whitened error (0: none): a loop that the
  // rest of the graph cannot agree with pulls linearly, not quadratically.
  double loop_huber = 0.0;
};

struct PoseGraphResult {
  std::map<KeyFrameId, Pose> T_c_w;  // every pose, the fixed one included
  bool usable = false;
  double initial_cost = 0.0, final_cost = 0.0;
  int iterations = 0;
};

// The whitened error of an edge at the given poses (RelativePoseResidual's, times sqrt info).
Eigen::Matrix<double, 6, 1> PoseGraphEdgeError(const PoseGraphEdge& edge, const Pose& T_i_w, const Pose& T_j_w);

// Throws std::invalid_argument for an edge on an unknown pose, a non positive-definite
// information, or an unknown fixed pose.
PoseGraphResult OptimisePoseGraph(const PoseGraphProblem& problem, const PoseGraphSettings& settings);

}  // namespace bimslam::slam
