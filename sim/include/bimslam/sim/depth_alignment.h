// Registering a depth image into a colour camera, as librealsense's rs2::align does: every valid
// depth pixel's footprint (its four corners at its depth) is carried into the colour camera and
// filled there with a z-buffer, so the registered image has no cracks and keeps the nearest
// surface where several land on one pixel. Used by the renderer and by the bag reader.
#pragma once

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

 private:
  CameraModel depth_camera_, colour_camera_;
  Pose T_colour_depth_;
  std::vector<Eigen::Vector3d> corners_;  // depth pixel corner rays, z = 1, (W+1) x (H+1)
};

}  // namespace bimslam::sim
