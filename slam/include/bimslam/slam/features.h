// ORB features of one RGB-D image: keypoints with their depth and virtual right coordinate,
// 256-bit descriptors, and a grid for the radius searches of projection matching.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

namespace bimslam::slam {

// A 256-bit rBRIEF descriptor (OpenCV's ORB bit pattern), compared by Hamming distance.
using Descriptor = std::array<std::uint64_t, 4>;

inline int HammingDistance(const Descriptor& a, const Descriptor& b) {
  return __builtin_popcountll(a[0] ^ b[0]) + __builtin_popcountll(a[1] ^ b[1]) + __builtin_popcountll(a[2] ^ b[2]) +
         __builtin_popcountll(a[3] ^ b[3]);
}

// The image pyramid's geometry: level l is the image shrunk by scale_factor^l. A keypoint's
// position uncertainty grows with its level (sigma = scale^l pixels), as in ORB-SLAM.
struct ScalePyramid {
  ScalePyramid() = default;
  ScalePyramid(int levels, double scale_factor);
  int levels() const { return static_cast<int>(scale.size()); }
  double scale_factor = 1.2;
  double log_scale_factor = 0.0;
  std::vector<double> scale, inv_scale, sigma2, inv_sigma2;
};

struct Keypoint {
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();              // as detected (distorted), level-0 pixels
  Eigen::Vector2d uv_undistorted = Eigen::Vector2d::Zero();  // on the ideal pinhole
  double angle_deg = 0.0;                                    // orientation (intensity centroid)
  double response = 0.0;                                     // FAST score
  int octave = 0;                                            // pyramid level
  // Metres along the optical axis; NaN without valid depth.
  double depth = std::numeric_limits<double>::quiet_NaN();
  // Virtual right-image u = u - b*f/z on the ideal pinhole; negative without depth.
  double u_right = -1.0;
  bool has_depth() const { return u_right >= 0.0; }
};

// Keypoints bucketed into grid cells over the undistorted image bounds.
class FeatureGrid {
 public:
  FeatureGrid() = default;
  FeatureGrid(const std::vector<Keypoint>& keypoints, double min_u, double max_u, double min_v, double max_v);
  // Indices of keypoints within `radius` pixels (square window) of (u, v) whose octave lies in
  // [min_level, max_level] (max_level < 0: any); in increasing index order.
  std::vector<int> InArea(const std::vector<Keypoint>& keypoints, double u, double v, double radius, int min_level = 0,
                          int max_level = -1) const;

 private:
  static constexpr int kCols = 64;
  static constexpr int kRows = 48;
  double min_u_ = 0.0, min_v_ = 0.0, cell_w_inv_ = 0.0, cell_h_inv_ = 0.0;
  std::vector<std::vector<int>> cells_;
};

struct Features {
  std::vector<Keypoint> keypoints;
  std::vector<Descriptor> descriptors;
  FeatureGrid grid;
  size_t size() const { return keypoints.size(); }
};

}  // namespace bimslam::slam
