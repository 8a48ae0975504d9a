// Registering a depth image into a colour camera, as librealsense's rs2::align does: every valid
// depth pixel's footprint (its four corners at its depth) is carried into the colour camera and
// filled there with a z-buffer, so the registered image has no cracks and keeps the nearest
// surface where several land on one pixel. Used by the renderer and by the bag reader.
#pragma once

#include <cstdint>
#include <mutex>
#include <vector>

#include "bimslam/core/camera_model.h"
#include "bimslam/core/image.h"
#include "bimslam/core/pose.h"

namespace bimslam::sim {

class WorkerPool;

class DepthAligner {
 public:
  DepthAligner(const CameraModel& depth_camera, const CameraModel& colour_camera, const Pose& T_colour_depth);
  // depth in metres along the depth camera's axis (NaN invalid) -> the same in the colour camera.
  Image<float> Align(const Image<float>& depth, const WorkerPool* pool = nullptr) const;
  // The same into `aligned`, reusing its pixels when it already has the colour camera's size.
  // The result does not depend on the pool's threads.
  void Align(const Image<float>& depth, Image<float>& aligned, const WorkerPool* pool = nullptr) const;

 private:
  // One depth pixel's footprint in the colour image: the pixel rectangle [a0, a1] x [b0, b1]
  // (empty when a0 > a1) and its depth there.
  struct Splat {
    std::int16_t a0, a1, b0, b1;
    float z;
  };
  CameraModel depth_camera_, colour_camera_;
  Pose T_colour_depth_;
  // Depth pixel corner rays (z = 1, (W+1) x (H+1)) rotated into the colour camera, so that a
  // corner at depth z lands at z * corner + t in the colour camera.
  std::vector<Eigen::Vector3d> corners_;
  // No rotation and no distortion: every corner of a pixel has the pixel's depth, and
  // the footprint's bounds come from two corners in x and two in y.
  bool pinhole_translation_ = false;
  std::vector<double> corner_x_;  // then the corners' x per column (the same in every row)
  // Per-call work space, reused between calls (Align holds the mutex while it uses them).
  mutable std::mutex mutex_;
  mutable std::vector<Splat> splats_;
  mutable std::vector<int> row_b0_, row_b1_;  // per depth row: the rows its splats cover
};

}  // namespace bimslam::sim
