#include "bimslam/core/camera_model.h"

#include <gtest/gtest.h>

namespace bimslam {
namespace {

// TUM freiburg2 intrinsics with their published distortion (shared/data/README.md).
CameraModel TumFr2() {
  CameraModel c;
  c.fx = 520.9;
  c.fy = 521.0;
  c.cx = 325.1;
  c.cy = 249.7;
  c.distortion = {0.2312, -0.7849, -0.0033, -0.0001, 0.9172};
  return c;
}

TEST(CameraModel, PinholeProjectionOfKnownPoint) {
  CameraModel c;
  c.fx = 500.0;
  c.fy = 400.0;
  c.cx = 320.0;
  c.cy = 240.0;
  const auto uv = c.Project({0.2, -0.1, 2.0});
  ASSERT_TRUE(uv.has_value());
  EXPECT_DOUBLE_EQ(uv->x(), 320.0 + 500.0 * 0.1);
  EXPECT_DOUBLE_EQ(uv->y(), 240.0 - 400.0 * 0.05);
  EXPECT_FALSE(c.Project({0.0, 0.0, -1.0}).has_value());
  EXPECT_FALSE(c.Project({0.0, 0.0, 0.0}).has_value());
}

TEST(CameraModel, UnprojectInvertsProjectWithDistortion) {
  const CameraModel c = TumFr2();
  for (int v = 0; v < c.height; v += 40) {
    for (int u = 0; u < c.width; u += 40) {
      const double z = 0.5 + 0.01 * u;
      const Eigen::Vector3d p = c.Unproject(Eigen::Vector2d(u, v), z);
      EXPECT_DOUBLE_EQ(p.z(), z);
      const auto uv = c.Project(p);
      ASSERT_TRUE(uv.has_value());
      EXPECT_NEAR(uv->x(), u, 1e-6);
      EXPECT_NEAR(uv->y(), v, 1e-6);
    }
  }
}

TEST(CameraModel, ScalingKeepsRaysThroughTheSameImagePoints) {
  const CameraModel c = TumFr2();
  const CameraModel half = c.Scaled(320, 240);
  EXPECT_EQ(half.width, 320);
  EXPECT_DOUBLE_EQ(half.fx, c.fx / 2.0);
  const Eigen::Vector3d p(0.3, -0.2, 1.7);
  const Eigen::Vector2d full = *c.Project(p);
  const Eigen::Vector2d small = *half.Project(p);
  // Pixel centres at integer coordinates: u' + 0.5 = (u + 0.5) / 2.
  EXPECT_NEAR(small.x() + 0.5, (full.x() + 0.5) / 2.0, 1e-12);
  EXPECT_NEAR(small.y() + 0.5, (full.y() + 0.5) / 2.0, 1e-12);
}

TEST(CameraModel, ValidateNamesEveryProblem) {
  CameraModel c;
  EXPECT_TRUE(c.Validate().empty());
  c.fx = 0.0;
  c.width = -1;
  EXPECT_EQ(c.Validate().size(), 2u);
}

}  // namespace
}  // namespace bimslam
