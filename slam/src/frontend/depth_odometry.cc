#include "frontend/depth_odometry.h"

#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd.hpp>

namespace bimslam::slam {

DepthOdometry::DepthOdometry(const CameraModel& camera, const DeadReckoningOptions& options) : options_(options) {
  // Work at a quarter of 848x480 (or half of 424x240): ICP's cost grows with the pixels while the
  // pose it gives from two walls and a floor hardly improves (the planes are what constrain it).
  while (camera.width / (2 * scale_) >= options.working_width_px) scale_ *= 2;
  const double s = 1.0 / scale_;
  // Pixel centres: u' = (u + 0.5) s - 0.5.
  K_ = (cv::Mat_<float>(3, 3) << camera.fx * s, 0, (camera.cx + 0.5) * s - 0.5, 0, camera.fy * s,
        (camera.cy + 0.5) * s - 0.5, 0, 0, 1);
  odometry_ = cv::rgbd::RgbdICPOdometry::create(K_, static_cast<float>(options_.min_depth_m),
                                                static_cast<float>(options_.max_depth_m));
}

void DepthOdometry::Convert(const RgbdFrame& frame, cv::Mat* grey, cv::Mat* depth) const {
  const cv::Mat rgb(frame.colour.height(), frame.colour.width(), CV_8UC3, const_cast<Rgb8*>(frame.colour.data()));
  const cv::Mat z(frame.depth.height(), frame.depth.width(), CV_32FC1, const_cast<float*>(frame.depth.data()));
  cv::Mat g;
  cv::cvtColor(rgb, g, cv::COLOR_RGB2GRAY);
  if (scale_ == 1) {
    *grey = g;
    *depth = z.clone();
    return;
  }
  // Grey by area averaging; depth by picking one pixel per block (averaging would blend the
  // depths of the two sides of an edge into points on neither).
  cv::resize(g, *grey, cv::Size(g.cols / scale_, g.rows / scale_), 0, 0, cv::INTER_AREA);
  *depth = cv::Mat(grey->rows, grey->cols, CV_32FC1);
  for (int v = 0; v < depth->rows; ++v) {
    const float* in = z.ptr<float>(v * scale_ + scale_ / 2);
    float* out = depth->ptr<float>(v);
    for (int u = 0; u < depth->cols; ++u) out[u] = in[u * scale_ + scale_ / 2];
  }
}

void DepthOdometry::Remember(const RgbdFrame& frame) { Convert(frame, &previous_grey_, &previous_depth_); }

std::optional<Pose> DepthOdometry::Motion(const RgbdFrame& frame, const Pose& guess_T_current_previous) const {
  if (previous_grey_.empty()) return std::nullopt;
  cv::Mat grey, depth;
  Convert(frame, &grey, &depth);
  // Source = this frame, destination = the previous one: Rt maps this frame's points into the
  // previous frame (dst_p = Rt * src_p), i.e. T_previous_current. From the guess first, then, if
  // that fails (a guess spoilt by a turn the camera stopped), from rest.
  cv::Mat Rt;
  bool solved = false;
  for (const Pose& start : {guess_T_current_previous, Pose()}) {
    const Eigen::Matrix4d guess = start.Inverse().Matrix();
    cv::Mat init(4, 4, CV_64FC1);
    for (int r = 0; r < 4; ++r) {
      for (int k = 0; k < 4; ++k) init.at<double>(r, k) = guess(r, k);
    }
    solved = odometry_->compute(grey, depth, cv::Mat(), previous_grey_, previous_depth_, cv::Mat(), Rt, init) && !Rt.empty();
    if (solved) break;
  }
  if (!solved) return std::nullopt;
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) R(r, k) = Rt.at<double>(r, k);
    t(r) = Rt.at<double>(r, 3);
  }
  if (!R.allFinite() || !t.allFinite()) return std::nullopt;
  const Pose T_previous_current(Eigen::Quaterniond(R).normalized(), t);
  if (T_previous_current.translation().norm() > options_.max_step_m ||
      Eigen::AngleAxisd(T_previous_current.quaternion()).angle() > options_.max_step_rad) {
    return std::nullopt;
  }
  return T_previous_current.Inverse();
}

}  // namespace bimslam::slam
