// Descriptor matching for tracking and mapping: projection search (motion model, local map,
// fusion), brute-force search with a ratio test (reference keyframe, relocalisation), and the
// epipolar search that pairs unmatched keypoints of two keyframes for triangulation.
#pragma once

#include <vector>

#include "backend/reprojection.h"
#include "bimslam/core/pose.h"
#include "bimslam/slam/features.h"
#include "bimslam/slam/map.h"

namespace bimslam::slam {

inline constexpr int kDescriptorHigh = 100;  // ORB-SLAM's TH_HIGH
inline constexpr int kDescriptorLow = 50;    // TH_LOW

// Pixel of a camera-frame point on the undistorted image; false behind the camera.
bool ProjectToPixel(const Eigen::Vector3d& p_c, const PinholeIntrinsics& k, Eigen::Vector2d* uv);

struct ProjectedPoint {
  PointId id = kNoId;
  Eigen::Vector3d p_w;
  Descriptor descriptor{};
  int min_level = 0, max_level = -1;  // keypoint levels to consider
  double radius = 10.0;               // pixels
  double angle_deg = -1.0;            // observed orientation for the rotation check (< 0: none)
};

// A map point to search for from `distance_m` away: at its predicted pyramid level and the
// levels either side, within radius_px scaled to that level.
ProjectedPoint AtPredictedScale(const MapPoint& p, double distance_m, const ScalePyramid& pyramid, double radius_px);

struct ProjectionSearch {
  int max_distance = kDescriptorHigh;
  double ratio = 1.0;  // best / second best (at the same level) below this; 1: off
  bool check_orientation = false;
  bool check_depth = true;  // the keypoint's u_r must agree with the projection's
};

// Matches each point to the best free keypoint near its projection. `matches` holds a PointId
// per keypoint (kNoId where free) and is filled in; returns the number of new matches.
int SearchByProjection(const Features& features, const Pose& T_c_w, const PinholeIntrinsics& k,
                       const std::vector<ProjectedPoint>& points, const ProjectionSearch& search,
                       std::vector<PointId>* matches);

// For each keypoint of `from` with a point (from_points[i] != kNoId), the best keypoint of `to`
// by descriptor (<= kDescriptorLow, ratio test, orientation consistency); each keypoint of
// `to` at most once. Returns a PointId per keypoint of `to`.
std::vector<PointId> MatchByDescriptor(const Features& from, const std::vector<PointId>& from_points,
                                       const Features& to, double ratio, int* matched);

struct EpipolarPair {
  int index1, index2;
};

// Pairs of keypoints without points in keyframes 1 and 2 that match by descriptor and lie
// within the epipolar band given the keyframes' poses.
std::vector<EpipolarPair> SearchForTriangulation(const KeyFrame& kf1, const KeyFrame& kf2, const PinholeIntrinsics& k,
                                                 const ScalePyramid& pyramid);

}  // namespace bimslam::slam
