#include "bimslam/sim/bag_source.h"

#include <gtest/gtest.h>

#include "bimslam/core/input_error.h"
#include "support/test_support.h"

namespace bimslam::sim {
namespace {

TEST(BagSource, ReadsTheSharedRealSenseRecording) {
  const std::string path = bimslam::testing::SharedData("bag/realsense_single_depth_color_640x480.bag");
  BIMSLAM_REQUIRE_SHARED(path);
  BagSource source(path);
  EXPECT_EQ(source.size(), 1u);  // one depth and one colour frame
  const CameraModel colour = source.camera(), depth = source.depth_camera();
  EXPECT_EQ(colour.width, 640);
  EXPECT_EQ(depth.width, 640);
  // A D4xx at 640x480: depth fx ~380-390 px (87 deg), colour ~600-620 px (69 deg).
  EXPECT_GT(depth.fx, 300.0);
  EXPECT_LT(depth.fx, 700.0);
  EXPECT_GT(colour.fx, 300.0);
  EXPECT_NEAR(source.depth_unit_m(), 0.001, 1e-6);
  // The colour imager sits a few centimetres beside the depth origin.
  EXPECT_LT(source.T_colour_depth().translation().norm(), 0.1);
  const auto frame = source.Next();
  ASSERT_TRUE(frame);
  EXPECT_FALSE(frame->T_w_c.has_value());  // a plain recording has no ground truth
  int valid = 0;
  for (int v = 0; v < 480; v += 4) {
    for (int u = 0; u < 640; u += 4) {
      const float z = frame->frame.depth(u, v);
      if (std::isnan(z)) continue;
      ++valid;
      EXPECT_GT(z, 0.1f);
      EXPECT_LT(z, 65.6f);  // 16 bits of millimetres
    }
  }
  EXPECT_GT(valid, 0);
  EXPECT_FALSE(source.Next());
}

TEST(BagSource, BadFilesAreErrors) {
  bimslam::testing::TempDir dir;
  bimslam::testing::WriteText(dir.File("x.bag"), "not a bag");
  EXPECT_THROW(BagSource(dir.File("x.bag")), InputError);
  EXPECT_THROW(BagSource(dir.File("missing.bag")), InputError);
}

}  // namespace
}  // namespace bimslam::sim
