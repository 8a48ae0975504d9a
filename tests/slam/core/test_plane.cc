#include "bimslam/core/plane.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace bimslam {
namespace {

Eigen::Vector3d RotZ(const Eigen::Vector3d& v, double angle) {
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()) * v;
}

TEST(Plane, HessianFormAndSignedDistance) {
  const Plane p = Plane::FromPointNormal({0.0, 0.0, 2.0}, {0.0, 0.0, 3.0});
  EXPECT_DOUBLE_EQ(p.normal().norm(), 1.0);
  EXPECT_DOUBLE_EQ(p.d(), -2.0);
  EXPECT_DOUBLE_EQ(p.distance(), 2.0);
  EXPECT_DOUBLE_EQ(p.SignedDistance({5.0, -1.0, 3.5}), 1.5);
  EXPECT_DOUBLE_EQ(p.SignedDistance({0.0, 0.0, 0.0}), -2.0);
}

TEST(Plane, TransformEqualsTransformingThreeOfItsPoints) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector3d n = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    const Plane plane(n, 3.0 * u(rng));
    // Three non-collinear points on the plane.
    const Eigen::Vector3d origin = -plane.d() * n;
    const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
    const Eigen::Vector3d p0 = origin, p1 = origin + 2.0 * e1, p2 = origin + 1.5 * e2;
    Pose::Vector6 xi;
    for (int i = 0; i < 6; ++i) xi[i] = 2.0 * u(rng);
    const Pose T = Pose::Exp(xi);
    const Plane moved = plane.Transformed(T);
    const Eigen::Vector3d q0 = T * p0, q1 = T * p1, q2 = T * p2;
    EXPECT_NEAR(moved.SignedDistance(q0), 0.0, 1e-12);
    EXPECT_NEAR(moved.SignedDistance(q1), 0.0, 1e-12);
    EXPECT_NEAR(moved.SignedDistance(q2), 0.0, 1e-12);
    // Orientation follows too: the normal is the rotated one (same side).
    const Eigen::Vector3d n_from_points = (q1 - q0).cross(q2 - q0).normalized();
    EXPECT_NEAR(std::abs(n_from_points.dot(moved.normal())), 1.0, 1e-12);
    EXPECT_LT((moved.normal() - T.quaternion() * n).norm(), 1e-12);
  }
}

TEST(Plane, MinimalFormMatchesDefinitionAndRoundTrips) {
  const Plane p(UnitFromAngles(0.7, -0.3), -4.0);
  EXPECT_NEAR(p.Azimuth(), 0.7, 1e-15);
  EXPECT_NEAR(p.Elevation(), -0.3, 1e-15);
  EXPECT_NEAR(p.distance(), 4.0, 1e-15);
  EXPECT_TRUE(Plane::FromMinimal(p.Minimal()).IsApprox(p, 1e-14));
  // R(n) = Rz(az) Ry(-el) maps e_x onto the normal.
  EXPECT_LT((p.Basis() * Eigen::Vector3d::UnitX() - p.normal()).norm(), 1e-15);
  EXPECT_NEAR(p.Basis().determinant(), 1.0, 1e-14);
}

TEST(Plane, OminusIsZeroForEqualPlanes) {
  const Plane p(Eigen::Vector3d(0.3, -0.8, 0.1), 2.5);
  EXPECT_LT(Ominus(p, p).norm(), 1e-15);
}

TEST(Plane, OminusKnownPairs) {
  // a: the plane x = 1 (normal +x, distance 1).
  const Plane a(Eigen::Vector3d::UnitX(), -1.0);
  // b: normal turned by +0.1 rad about z, 1.5 m from the origin: azimuth difference 0.1,
  // distance difference 1 - 1.5 = -0.5.
  const Plane b(RotZ(Eigen::Vector3d::UnitX(), 0.1), -1.5);
  const Eigen::Vector3d ab = Ominus(a, b);
  EXPECT_NEAR(ab.x(), 0.1, 1e-15);
  EXPECT_NEAR(ab.y(), 0.0, 1e-15);
  EXPECT_NEAR(ab.z(), -0.5, 1e-15);
  // The other way round: angle and distance both change sign.
  const Eigen::Vector3d ba = Ominus(b, a);
  EXPECT_NEAR(ba.x(), -0.1, 1e-15);
  EXPECT_NEAR(ba.z(), 0.5, 1e-15);
  // Elevation: normal tilted up by 0.2 rad.
  const Plane c(UnitFromAngles(0.0, 0.2), -1.0);
  const Eigen::Vector3d ac = Ominus(a, c);
  EXPECT_NEAR(ac.x(), 0.0, 1e-15);
  EXPECT_NEAR(ac.y(), 0.2, 1e-15);
  EXPECT_NEAR(ac.z(), 0.0, 1e-15);
  // Relative, not absolute: the same relative tilt about a wall facing +y.
  const Plane d(Eigen::Vector3d::UnitY(), -3.0);
  const Plane e(UnitFromAngles(M_PI / 2 + 0.1, 0.0), -3.0);
  EXPECT_NEAR(Ominus(d, e).x(), 0.1, 1e-15);
}

TEST(Plane, OppositeFacesOfAWallAreFarApart) {
  // The two faces of a 0.2 m wall: normals anti-parallel, 0.2 m apart.
  const Plane front(Eigen::Vector3d::UnitY(), -0.1);
  const Plane back(-Eigen::Vector3d::UnitY(), -0.1);
  EXPECT_NEAR(std::abs(Ominus(front, back).x()), M_PI, 1e-12);
  // The same surface with flipped orientation is far too.
  EXPECT_NEAR(std::abs(Ominus(front, front.Flipped()).x()), M_PI, 1e-12);
}

TEST(Plane, OplusIsTheLocalInverseOfOminus) {
  const Plane p(Eigen::Vector3d(0.2, 0.9, -0.1), 1.7);
  EXPECT_TRUE(p.Oplus(Eigen::Vector3d::Zero()).IsApprox(p, 1e-15));
  const Eigen::Vector3d delta(0.05, -0.03, 0.4);
  const Eigen::Vector3d back = Ominus(p, p.Oplus(delta));
  EXPECT_NEAR(back.x(), delta.x(), 1e-14);
  EXPECT_NEAR(back.y(), delta.y(), 1e-14);
  EXPECT_NEAR(back.z(), -delta.z(), 1e-14);
}

}  // namespace
}  // namespace bimslam
