// The peers on the real subsets, end to end (label e2e): frames from the readers, odometry from
// Open3D and OpenCV, ATE from bench::eval.
#include <gtest/gtest.h>

#include "bimslam/bench/eval.h"
#include "bimslam/bench/peers.h"
#include "bimslam/core/input_error.h"
#include "bimslam/sim/frame_source.h"
#include "support/test_support.h"

namespace bimslam::bench {
namespace {

struct Score {
  double ate = 0.0, tracked = 0.0;
};

Score Replay(sim::FrameSource& source, const std::string& mode, size_t max_frames) {
  auto peer = MakePeer(mode, source.camera());
  StampedTrajectory estimate, truth;
  size_t frames = 0;
  while (auto f = source.Next()) {
    if (frames++ >= max_frames) break;
    if (auto pose = peer->Track(f->frame)) estimate.push_back({f->frame.t_ns, *pose});
    truth.push_back({f->frame.t_ns, *f->T_w_c});
  }
  return {ComputeAte(truth, estimate).stats.rmse, TrackedFraction(estimate.size(), std::min(frames, max_frames))};
}

// On TUM fr2/desk both peers reach 4-6 mm ATE over the first 50 frames at fr2's calibrated depth
// scale (about 7 mm at TUM's nominal 5000 per metre; bench/RESULTS.md);
// a Kinect's depth noise at the desk's 1-2 m is 3-6 mm, so 15 mm flags a broken pipeline
// (a wrong depth factor, intrinsics or pose convention gives centimetres to decimetres).
TEST(PeersE2e, OpenCvOdometryOnTumFr2Desk) {
  const std::string folder = bimslam::testing::SharedData("rgbd/tum_fr2_desk_50");
  BIMSLAM_REQUIRE_SHARED(folder);
  sim::TumSource source(folder, sim::CameraPreset("tum-fr2"), sim::CameraPresetDepthFactor("tum-fr2"));
  const Score s = Replay(source, "opencv-odometry", 50);
  EXPECT_EQ(s.tracked, 1.0);
  EXPECT_LT(s.ate, 0.015);
}

TEST(PeersE2e, Open3dOdometryOnTumFr2Desk) {
  const std::string folder = bimslam::testing::SharedData("rgbd/tum_fr2_desk_50");
  BIMSLAM_REQUIRE_SHARED(folder);
  sim::TumSource source(folder, sim::CameraPreset("tum-fr2"), sim::CameraPresetDepthFactor("tum-fr2"));
  const Score s = Replay(source, "open3d-odometry", 25);
  EXPECT_EQ(s.tracked, 1.0);
  EXPECT_LT(s.ate, 0.015);
}

TEST(Peers, UnknownModeIsAnError) { EXPECT_THROW(MakePeer("orb-slam2", sim::CameraPreset("tum-fr1")), InputError); }

}  // namespace
}  // namespace bimslam::bench
