// RealSense recordings (ROS 1 bag, as the RealSense viewer writes them) as a frame source:
// depth (z16) and colour (rgb8) streams with their intrinsics, the depth unit and the
// depth-to-colour extrinsics read from the bag, depth registered to colour with the same
// alignment as the simulator's. Read through Debian's rosbag_storage.
#pragma once

#include <string>
#include <vector>

#include "bimslam/sim/depth_alignment.h"
#include "bimslam/sim/frame_source.h"

namespace bimslam::sim {

class BagSource : public FrameSource {
 public:
  // Throws InputError naming the file for a missing or unreadable bag, or one without depth and
  // colour streams.
  explicit BagSource(const std::string& path);
  ~BagSource() override;

  CameraModel camera() const override { return colour_camera_; }
  CameraModel depth_camera() const { return depth_camera_; }
  // The D435(i)'s: its datasheet's disparity noise and baseline at the recorded depth imager's fx.
  std::optional<double> depth_noise_at_1m() const override;
  double depth_unit_m() const { return depth_unit_m_; }
  Pose T_colour_depth() const { return T_colour_depth_; }
  std::optional<SourceFrame> Next() override;
  size_t size() const override { return pairs_.size(); }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string path_;
  CameraModel depth_camera_, colour_camera_;
  double depth_unit_m_ = 0.001;
  Pose T_colour_depth_;
  std::vector<std::pair<size_t, size_t>> pairs_;  // indices of (colour, depth) messages
  size_t next_ = 0;
};

}  // namespace bimslam::sim
