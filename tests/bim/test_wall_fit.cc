#include "bimslam/bim/wall_fit.h"

#include <gtest/gtest.h>

#include <cmath>

namespace bimslam::bim {
namespace {

using V = Eigen::Vector3d;

// A prism over a footprint polygon (counter-clockwise), from z0 to z1: side quads, top, bottom.
std::vector<Polygon3> Prism(const std::vector<Eigen::Vector2d>& footprint, double z0, double z1) {
  std::vector<Polygon3> faces;
  Polygon3 top, bottom;
  for (size_t i = 0; i < footprint.size(); ++i) {
    const auto& a = footprint[i];
    const auto& b = footprint[(i + 1) % footprint.size()];
    faces.push_back({V(a.x(), a.y(), z0), V(b.x(), b.y(), z0), V(b.x(), b.y(), z1), V(a.x(), a.y(), z1)});
    top.push_back(V(a.x(), a.y(), z1));
    bottom.insert(bottom.begin(), V(a.x(), a.y(), z0));
  }
  faces.push_back(top);
  faces.push_back(bottom);
  return faces;
}

TEST(WallFit, BoxGivesItsCentreLineThicknessAndHeight) {
  const WallFit fit = FitWall(Prism({{1, 2}, {6, 2}, {6, 2.3}, {1, 2.3}}, 0.5, 3.5));
  ASSERT_TRUE(fit.wall) << fit.reason;
  EXPECT_NEAR(fit.wall->thickness, 0.3, 1e-12);
  EXPECT_NEAR(fit.wall->height, 3.0, 1e-12);
  EXPECT_NEAR(fit.wall->length(), 5.0, 1e-12);
  EXPECT_LT((fit.wall->start - V(1, 2.15, 0.5)).norm(), 1e-12);
  EXPECT_LT((fit.wall->end - V(6, 2.15, 0.5)).norm(), 1e-12);
  Wall named = *fit.wall;  // FitWall leaves the id to its caller
  named.id = "box";
  const auto problems = named.Validate();
  EXPECT_TRUE(problems.empty()) << (problems.empty() ? "" : problems.front());
}

TEST(WallFit, DirectionHintOrientsTheCentreLine) {
  const auto box = Prism({{1, 2}, {6, 2}, {6, 2.3}, {1, 2.3}}, 0.0, 3.0);
  const WallFit fit = FitWall(box, {}, V(-1, 0, 0));
  ASSERT_TRUE(fit.wall);
  EXPECT_NEAR(fit.wall->start.x(), 6.0, 1e-12);
  EXPECT_NEAR(fit.wall->normal.y(), -1.0, 1e-12);
}

TEST(WallFit, RotatedWallWithMitredEnd) {
  // 4 m long, 0.2 m thick, at 30 degrees, one end cut at 45 degrees: the faces are unchanged.
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  const Eigen::Vector2d d(c, s), n(-s, c);
  const auto at = [&](double along, double across) -> Eigen::Vector2d { return along * d + across * n; };
  const WallFit fit = FitWall(Prism({at(0, -0.1), at(4.0, -0.1), at(4.2, 0.1), at(0, 0.1)}, 0.0, 2.7));
  ASSERT_TRUE(fit.wall) << fit.reason;
  EXPECT_NEAR(fit.wall->thickness, 0.2, 1e-9);
  EXPECT_NEAR(std::abs(fit.wall->normal.dot(V(n.x(), n.y(), 0))), 1.0, 1e-12);
  // The centre line spans the solid's full extent along the wall.
  EXPECT_NEAR(fit.wall->length(), 4.2, 1e-9);
}

TEST(WallFit, CurvedWallIsSkippedWithReason) {
  std::vector<Eigen::Vector2d> footprint;
  const int segments = 16;
  for (int i = 0; i <= segments; ++i) {  // outer arc, radius 5, 90 degrees
    const double a = M_PI / 2 * i / segments;
    footprint.emplace_back(5.0 * std::cos(a), 5.0 * std::sin(a));
  }
  for (int i = segments; i >= 0; --i) {  // inner arc, radius 4.8
    const double a = M_PI / 2 * i / segments;
    footprint.emplace_back(4.8 * std::cos(a), 4.8 * std::sin(a));
  }
  const WallFit fit = FitWall(Prism(footprint, 0.0, 3.0));
  EXPECT_FALSE(fit.wall);
  EXPECT_NE(fit.reason.find("not a straight slab"), std::string::npos) << fit.reason;
}

TEST(WallFit, SlopedWallIsSkippedWithReason) {
  auto box = Prism({{0, 0}, {4, 0}, {4, 0.2}, {0, 0.2}}, 0.0, 3.0);
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(0.17, V::UnitX()).toRotationMatrix();
  for (auto& face : box) {
    for (auto& p : face) p = tilt * p;
  }
  const WallFit fit = FitWall(box);
  EXPECT_FALSE(fit.wall);
  EXPECT_NE(fit.reason.find("sloped"), std::string::npos) << fit.reason;
}

TEST(WallFit, GableWallIsAStraightSlab) {
  // A 6 m gable end: 2.5 m eaves, 4 m ridge, 0.3 m thick.
  const WallFit fit = [] {
    std::vector<Polygon3> faces;
    const Polygon3 front = {V(0, 0, 0), V(6, 0, 0), V(6, 0, 2.5), V(3, 0, 4), V(0, 0, 2.5)};
    Polygon3 back;
    for (auto it = front.rbegin(); it != front.rend(); ++it) back.push_back(*it + V(0, 0.3, 0));
    faces.push_back(front);
    faces.push_back(back);
    for (size_t i = 0; i < front.size(); ++i) {
      const V a = front[i], b = front[(i + 1) % front.size()];
      faces.push_back({b, a, a + V(0, 0.3, 0), b + V(0, 0.3, 0)});
    }
    return FitWall(faces);
  }();
  ASSERT_TRUE(fit.wall) << fit.reason;
  EXPECT_NEAR(fit.wall->height, 4.0, 1e-12);
  EXPECT_NEAR(fit.wall->thickness, 0.3, 1e-12);
}

TEST(WallFit, EmptySolid) {
  EXPECT_FALSE(FitWall({}).wall);
  EXPECT_EQ(FitWall({}).reason, "no body geometry");
}

TEST(WallFit, SpanOnWall) {
  Wall w;
  w.start = {0, 0, 1};
  w.end = {4, 0, 1};
  w.normal = Wall::NormalFor(w.start, w.end);
  const auto span = SpanOnWall(w, {V(1, -1, 1), V(2, 1, 3.1)});
  ASSERT_TRUE(span);
  EXPECT_DOUBLE_EQ(span->along_min, 1.0);
  EXPECT_DOUBLE_EQ(span->along_max, 2.0);
  EXPECT_DOUBLE_EQ(span->up_min, 0.0);
  EXPECT_NEAR(span->up_max, 2.1, 1e-15);
  EXPECT_FALSE(SpanOnWall(w, {}));
}

}  // namespace
}  // namespace bimslam::bim
