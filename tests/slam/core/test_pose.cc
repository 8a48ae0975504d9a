#include "bimslam/core/pose.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <sstream>

namespace bimslam {
namespace {

Pose::Vector6 RandomTangent(std::mt19937_64& rng, double max_angle) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Pose::Vector6 xi;
  for (int i = 0; i < 6; ++i) xi[i] = unit(rng);
  xi.head<3>() *= 5.0;
  const Eigen::Vector3d axis = xi.tail<3>().normalized();
  xi.tail<3>() = axis * max_angle * std::abs(unit(rng));
  return xi;
}

TEST(Pose, ExpLogRoundTripOverTheWholeAngleRange) {
  std::mt19937_64 rng(1);
  for (int i = 0; i < 500; ++i) {
    const Pose::Vector6 xi = RandomTangent(rng, 3.1);
    const Pose::Vector6 back = Pose::Exp(xi).Log();
    EXPECT_LT((back - xi).norm(), 1e-9) << "xi = " << xi.transpose();
  }
}

TEST(Pose, ExpLogRoundTripForTinyAngles) {
  std::mt19937_64 rng(2);
  for (double angle : {0.0, 1e-12, 1e-8, 1e-6, 9e-6, 2e-5, 1e-3, 9.9e-3, 1.01e-2, 0.05}) {
    Pose::Vector6 xi = RandomTangent(rng, 1.0);
    xi.tail<3>() = xi.tail<3>().normalized() * angle;
    // Rounding only: a few ulps of the translation's magnitude.
    EXPECT_LT((Pose::Exp(xi).Log() - xi).norm(), 1e-15 * (1.0 + 100.0 * xi.norm())) << "angle " << angle;
  }
}

TEST(Pose, ExpOfPureTranslationAndPureRotation) {
  Pose::Vector6 xi = Pose::Vector6::Zero();
  xi.head<3>() << 1.0, -2.0, 3.0;
  EXPECT_TRUE(Pose::Exp(xi).IsApprox(Pose(Eigen::Quaterniond::Identity(), {1.0, -2.0, 3.0})));
  xi.setZero();
  xi[5] = M_PI / 2.0;
  const Pose rotation = Pose::Exp(xi);
  EXPECT_LT((rotation * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-12);
}

TEST(Pose, LogOfExpMatchesMatrixExponential) {
  // exp of the 4x4 twist matrix, by its series, equals Pose::Exp.
  std::mt19937_64 rng(3);
  const Pose::Vector6 xi = RandomTangent(rng, 2.0);
  Eigen::Matrix4d twist = Eigen::Matrix4d::Zero();
  twist.topLeftCorner<3, 3>() = Hat(xi.tail<3>());
  twist.topRightCorner<3, 1>() = xi.head<3>();
  Eigen::Matrix4d sum = Eigen::Matrix4d::Identity(), term = Eigen::Matrix4d::Identity();
  for (int k = 1; k < 40; ++k) {
    term = term * twist / k;
    sum += term;
  }
  EXPECT_LT((Pose::Exp(xi).Matrix() - sum).norm(), 1e-10);
}

TEST(Pose, ComposeInverseAndAction) {
  std::mt19937_64 rng(4);
  for (int i = 0; i < 100; ++i) {
    const Pose a = Pose::Exp(RandomTangent(rng, 3.0));
    const Pose b = Pose::Exp(RandomTangent(rng, 3.0));
    const Eigen::Vector3d p(0.3, -1.2, 2.5);
    EXPECT_LT(((a * b) * p - a * (b * p)).norm(), 1e-12);
    EXPECT_TRUE((a * a.Inverse()).IsApprox(Pose::Identity(), 1e-12, 1e-12));
    EXPECT_LT(((a * b).Matrix() - a.Matrix() * b.Matrix()).norm(), 1e-12);
  }
}

TEST(Pose, InterpolateHitsEndpointsAndHalvesTheMotion) {
  const Pose a(Eigen::Quaterniond::Identity(), {0.0, 0.0, 0.0});
  const Pose b(Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ())), {2.0, 0.0, 4.0});
  EXPECT_TRUE(Pose::Interpolate(a, b, 0.0).IsApprox(a, 1e-12, 1e-12));
  EXPECT_TRUE(Pose::Interpolate(a, b, 1.0).IsApprox(b, 1e-12, 1e-12));
  const Pose mid = Pose::Interpolate(a, b, 0.5);
  EXPECT_NEAR(mid.quaternion().angularDistance(a.quaternion()), 0.5, 1e-12);
  EXPECT_LT((mid.translation() - Eigen::Vector3d(1.0, 0.0, 2.0)).norm(), 1e-12);
}

TEST(Pose, IsApproxRespectsTolerancesAndPrints) {
  const Pose a = Pose::Identity();
  const Pose b(Eigen::Quaterniond::Identity(), {1e-4, 0.0, 0.0});
  EXPECT_FALSE(a.IsApprox(b, 1e-5, 1e-5));
  EXPECT_TRUE(a.IsApprox(b, 2e-4, 1e-5));
  std::ostringstream s;
  s << b;
  EXPECT_NE(s.str().find("0.0001"), std::string::npos);
}

}  // namespace
}  // namespace bimslam
