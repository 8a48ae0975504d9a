// Frame-to-frame RGB-D odometry for the stretches where the features fail. On a construction
// site the camera often faces a bare wall, a dark corner or a floor slab: tens of ORB keypoints,
// too few to hold the pose against the map, while the depth still sees two walls and the floor
// (which fix all six degrees of freedom). There the tracker dead-reckons on the depth (and
// what texture there is) with OpenCV contrib's RgbdICPOdometry between consecutive frames,
// until the features find the map again or a keyframe can be started in the same map.
#pragma once

#include <optional>

#include <opencv2/core.hpp>
#include <opencv2/rgbd.hpp>

#include "bimslam/core/camera_model.h"
#include "bimslam/core/pose.h"
#include "bimslam/core/rgbd_frame.h"
#include "bimslam/slam/options.h"

namespace bimslam::slam {

class DepthOdometry {
 public:
  DepthOdometry(const CameraModel& camera, const DeadReckoningOptions& options);

  // The next frame (grey and depth at the working resolution, converted once); the one before
  // becomes the previous frame.
  void Push(const RgbdFrame& frame);

  // T_current_previous from the previous frame to the one pushed last, starting from guess;
  // nullopt without two frames, when the depth does not fix every direction, when the solver
  // fails, or when the motion is beyond what a handheld camera does between two frames.
  std::optional<Pose> Motion(const Pose& guess_T_current_previous) const;

 private:
  void Convert(const RgbdFrame& frame, cv::Mat* grey, cv::Mat* depth) const;

  DeadReckoningOptions options_;
  int scale_ = 1;  // the working image is 1/scale_ of the frame in each direction
  cv::Mat K_;
  cv::Ptr<cv::rgbd::RgbdICPOdometry> odometry_;
  cv::Mat previous_grey_, previous_depth_, grey_, depth_;
};

// The up direction in the camera frame from the level surfaces in a frame's depth (the floor, a
// table top): the area-weighted mean normal of the planar 16x16-pixel cells (fitted in inverse
// depth, where the sensor noise is even) that face the camera from below (within max_angle_deg
// of `prior_up_c`, at least min_drop_m below it), refined over the cells within max_spread_deg
// of it; nullopt with fewer than min_cells such cells. The prior is the accelerometer's up
// (GravityOptions::max_accelerometer_error_deg) or, without one, the camera's -y, the camera
// held upright (GravityOptions::max_tilt_deg). With `sigma_rad`, also the direction's standard
// deviation per axis, from the kept cells' deviations from it (sum w^2 d^2 / (sum w)^2), at
// least GravityOptions::level_sigma_floor_deg.
std::optional<Eigen::Vector3d> UpFromLevelSurfaces(const RgbdFrame& frame, const CameraModel& camera,
                                                   const GravityOptions& options, const Eigen::Vector3d& prior_up_c,
                                                   double max_angle_deg, double* sigma_rad = nullptr);

}  // namespace bimslam::slam
