// External RGB-D odometry from Debian's libraries, run on the same frames as the SLAM core and
// scored the same way: `open3d-odometry` (Open3D's RGB-D odometry with the hybrid photometric
// and geometric term, frame to frame) and `opencv-odometry` (OpenCV contrib's
// cv::rgbd::RgbdICPOdometry). Both chain frame-to-frame motion with a constant-velocity guess.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bimslam/bim/model.h"
#include "bimslam/core/camera_model.h"
#include "bimslam/core/pose.h"
#include "bimslam/core/rgbd_frame.h"
#include "bimslam/core/trajectory_io.h"
#include "bimslam/slam/options.h"

namespace bimslam::bench {

class Peer {
 public:
  virtual ~Peer() = default;
  virtual std::string name() const = 0;
  // The camera pose of this frame in the first frame's frame; nullopt when odometry failed
  // (the frame is then counted as not tracked, and the next one is matched to the last good one).
  virtual std::optional<Pose> Track(const RgbdFrame& frame) = 0;
  // The world's up in the first frame's camera frame, as an IMU gives it (before the first Track).
  virtual void SetGravity(const Eigen::Vector3d& up_c) { (void)up_c; }
  // After the last frame. A SLAM mode replaces the estimate with its final poses (refined by
  // the bundle adjustments since each frame was tracked), each as anchor * pose; odometry keeps
  // the poses Track gave.
  virtual void Finish(const Pose& anchor, StampedTrajectory* estimate) {
    (void)anchor;
    (void)estimate;
  }
};

// The SLAM core's modes ("orb", "walls", "bim"), then the odometry peers.
std::vector<std::string> ModeNames();
std::vector<std::string> PeerNames();
// A SLAM mode or a peer by name; throws InputError naming the known ones for an unknown name.
// External programs ("external:NAME") are batch peers, run by the scenario runner on an export
// of the whole sequence (external_peer.h), not through this interface.
// The walls and bim modes segment walls as slam_options.walls.segmenter says, on every source
// alike (geometric by default: labelled frames do not choose a segmenter that reads them).
// The bim mode needs `prior` (the BIM as handed to the SLAM) and slam_options.bim.init_walls.
// With slam_mode, *slam_mode is the peer as a SLAM mode (MakeSlamMode below), nullptr for any
// other peer: for callers that score the SLAM's own outputs (its map, walls, loops).
class SlamMode;  // slam_mode.h
std::unique_ptr<Peer> MakePeer(const std::string& name, const CameraModel& camera,
                               const slam::SystemOptions& slam_options = {}, const bim::Model* prior = nullptr,
                               const SlamMode** slam_mode = nullptr);

// The SLAM core's mode of that name ("orb", "walls", "bim"), with the options the mode sets, as
// MakePeer makes it; nullptr for any other name. Callers that score the SLAM's own outputs (its
// map, walls, loops) take the mode from here instead of asking a Peer what it is.
std::unique_ptr<SlamMode> MakeSlamMode(const std::string& name, const CameraModel& camera,
                                       const slam::SystemOptions& slam_options = {}, const bim::Model* prior = nullptr);

}  // namespace bimslam::bench
