// The geometric check of a loop or merge candidate: keypoints of two keyframes matched by
// descriptor, each with its metric depth, so each pair is two 3-D points in the two cameras.
// A true revisit puts them in one rigid motion T_b_a; a look-alike place (the same appearance
// with other geometry behind it) does not. RANSAC on minimal samples of three pairs, solved
// and refitted on the inliers by Eigen's umeyama (least-squares rigid motion), then polished
// by Gauss-Newton on the inliers' Mahalanobis distances (the maximum-likelihood motion).
//
// A pair is an inlier when its residual e = p_b - T_b_a p_a lies inside the chi-square bound
// of its covariance, propagated from the sensor model: the pixel noise (sigma_px) lateral to
// the ray and the stereo depth noise sigma_z = noise_at_1m z^2 along it (RGB-D depth from
// disparity: the error in 1/z is constant), both points' covariances summed.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "bimslam/core/pose.h"

namespace bimslam::slam {

struct GeometricCheckOptions {
  // Depth noise sigma_z = depth_noise_at_1m z^2 (m): the D435 at 424x240 (0.08 px disparity
  // noise / (212 px x 0.05 m)); half that at 848x480.
  double depth_noise_at_1m = 0.0075;
  double depth_unit_m = 0.001;  // quantisation of the depth image, sigma = unit / sqrt(12)
  // Chi-square bound for 3 degrees of freedom: 11.34 keeps 99 % of true pairs.
  double chi2_threshold = 11.34;
  int min_inliers = 20;
  int max_iterations = 300;
  double confidence = 0.999;  // stops RANSAC early once this sure of the best sample
  // A sample whose triangle is smaller than this (m^2) in either camera fixes no rotation.
  double min_sample_area_m2 = 1e-3;
  int refinements = 3;  // umeyama refits on the inliers, then weighted Gauss-Newton steps
  std::uint64_t seed = 1;
  std::vector<std::string> Validate() const;
};

// One matched keypoint: its 3-D point in camera a and in camera b (OpenCV camera frames,
// z forward, z > 0), with its keypoint's position sigma in pixels in each image (the pyramid
// level's scale, 1 at level 0).
struct PointPair {
  Eigen::Vector3d p_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_b = Eigen::Vector3d::Zero();
  double pixel_sigma_a = 1.0;
  double pixel_sigma_b = 1.0;
};

enum class GeometricCheckStatus { kAccepted, kTooFewPairs, kTooFewInliers };

struct GeometricCheckResult {
  GeometricCheckStatus status = GeometricCheckStatus::kTooFewPairs;
  Pose T_b_a;  // the best motion found (also when rejected)
  int inliers = 0;
  std::vector<bool> inlier;  // per pair
  int iterations = 0;
  bool accepted() const { return status == GeometricCheckStatus::kAccepted; }
};

// The covariance of a camera-frame point measured at a pixel and a depth (see above).
Eigen::Matrix3d PointCovariance(const Eigen::Vector3d& p_c, double focal_px, double pixel_sigma,
                                const GeometricCheckOptions& options);

// focal_px: the depth camera's focal length in pixels (the pixel noise's lateral scale).
GeometricCheckResult CheckLoopGeometry(const std::vector<PointPair>& pairs, double focal_px,
                                       const GeometricCheckOptions& options);

}  // namespace bimslam::slam
