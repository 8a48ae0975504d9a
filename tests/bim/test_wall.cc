#include "bimslam/bim/model.h"

#include <gtest/gtest.h>

namespace bimslam::bim {
namespace {

Wall AlongX() {
  Wall w;
  w.id = "w";
  w.start = {1.0, 2.0, 0.5};
  w.end = {5.0, 2.0, 0.5};
  w.height = 3.0;
  w.thickness = 0.2;
  w.normal = Wall::NormalFor(w.start, w.end);
  return w;
}

TEST(Wall, DerivedGeometry) {
  const Wall w = AlongX();
  EXPECT_DOUBLE_EQ(w.length(), 4.0);
  EXPECT_EQ(w.normal, Eigen::Vector3d(0.0, 1.0, 0.0));  // left of +x
  EXPECT_EQ(w.centroid(), Eigen::Vector3d(3.0, 2.0, 2.0));
  EXPECT_TRUE(w.centre_plane().IsApprox(Plane(Eigen::Vector3d::UnitY(), -2.0), 1e-15));
  // Faces at +-t/2 with normals pointing away from the wall.
  EXPECT_TRUE(w.face(+1).IsApprox(Plane(Eigen::Vector3d::UnitY(), -2.1), 1e-15));
  EXPECT_TRUE(w.face(-1).IsApprox(Plane(-Eigen::Vector3d::UnitY(), 1.9), 1e-15));
  EXPECT_LT(w.face(+1).SignedDistance(w.centroid()), 0.0);
  EXPECT_LT(w.face(-1).SignedDistance(w.centroid()), 0.0);
  EXPECT_NEAR(w.face(+1).SignedDistance(w.face_centroid(+1)), 0.0, 1e-15);
  EXPECT_TRUE(w.Validate().empty());
}

TEST(Wall, ValidateCatchesBrokenInvariants) {
  Wall w = AlongX();
  w.normal = -w.normal;
  EXPECT_EQ(w.Validate().size(), 1u);
  w = AlongX();
  w.thickness = 0.0;
  w.height = -1.0;
  EXPECT_EQ(w.Validate().size(), 2u);
  w = AlongX();
  w.openings.push_back({"o", OpeningKind::kDoor, 3.5, 1.0, 0.0, 2.1});  // past the end
  EXPECT_EQ(w.Validate().size(), 1u);
}

TEST(Model, LookupsBoundingBoxAndDuplicates) {
  Model m;
  m.walls = {AlongX()};
  Wall other = AlongX();
  other.id = "v";
  other.start = {0.0, 0.0, 0.0};
  other.end = {0.0, 4.0, 0.0};
  other.normal = Wall::NormalFor(other.start, other.end);
  m.walls.push_back(other);
  ASSERT_NE(m.FindWall("v"), nullptr);
  EXPECT_EQ(*m.WallIndex("v"), 1u);
  EXPECT_EQ(m.FindWall("nope"), nullptr);
  const Eigen::AlignedBox3d box = m.BoundingBox();
  EXPECT_NEAR(box.min().x(), -0.1, 1e-15);
  EXPECT_NEAR(box.max().x(), 5.0, 1e-15);
  EXPECT_NEAR(box.max().z(), 3.5, 1e-15);
  EXPECT_TRUE(m.Validate().empty());
  m.walls.push_back(AlongX());
  EXPECT_EQ(m.Validate().size(), 1u);
}

}  // namespace
}  // namespace bimslam::bim
