// The reprojection residuals' Jacobians (Ceres autodiff) against central differences, in the
// ambient parameters and on the quaternion manifold, at random poses and points (fixed seed).
#include "backend/reprojection.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <random>

#include "bimslam/core/pose.h"

namespace bimslam::slam {
namespace {

const PinholeIntrinsics kIntrinsics{615.0, 612.0, 319.5, 239.5, 0.075 * 615.0};

struct Sample {
  Pose T_c_w;
  Eigen::Vector3d p_w;
};

// A random camera and a point 0.5-6 m in front of it, seen within the image.
Sample RandomSample(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0), depth(0.5, 6.0);
  Pose::Vector6 xi;
  for (int i = 0; i < 6; ++i) xi[i] = 2.0 * unit(rng);
  const Pose T_c_w = Pose::Exp(xi);
  const double z = depth(rng);
  const Eigen::Vector3d p_c(0.4 * z * unit(rng), 0.3 * z * unit(rng), z);
  return {T_c_w, T_c_w.Inverse() * p_c};
}

std::array<double, 7> Block(const Pose& T) {
  const Eigen::Quaterniond& q = T.quaternion();
  return {q.x(), q.y(), q.z(), q.w(), T.translation().x(), T.translation().y(), T.translation().z()};
}

// Central differences of the cost function with respect to coordinate `j` of block `b`, or,
// with a manifold, to tangent coordinate `j` through the manifold's Plus.
Eigen::VectorXd NumericalColumn(const ceres::CostFunction& cost, std::vector<std::vector<double>> blocks, int b, int j,
                                const ceres::Manifold* manifold) {
  constexpr double kStep = 1e-6;
  const int n = cost.num_residuals();
  Eigen::VectorXd plus(n), minus(n);
  const std::vector<double> x = blocks[b];
  for (const double sign : {1.0, -1.0}) {
    if (manifold) {
      Eigen::VectorXd delta = Eigen::VectorXd::Zero(manifold->TangentSize());
      delta[j] = sign * kStep;
      manifold->Plus(x.data(), delta.data(), blocks[b].data());
    } else {
      blocks[b][j] = x[j] + sign * kStep;
    }
    std::vector<const double*> pointers;
    for (const auto& block : blocks) pointers.push_back(block.data());
    EXPECT_TRUE(cost.Evaluate(pointers.data(), (sign > 0 ? plus : minus).data(), nullptr));
  }
  return (plus - minus) / (2.0 * kStep);
}

// Autodiff against central numerical differences, in the ambient space of every block and in
// the tangent space of the quaternion (J_ambient * PlusJacobian against differences through
// Plus). Ceres 2.1's GradientChecker is not used: with EigenQuaternionManifold it reported
// differences of up to 100 % in columns where plain central differences agree with autodiff
// to 1e-9 (checked by hand at the failing poses).
void ExpectJacobiansMatch(const ceres::CostFunction& cost, const ceres::Manifold& quaternion,
                          const std::vector<const double*>& parameters) {
  const std::vector<std::int32_t>& sizes = cost.parameter_block_sizes();
  ASSERT_EQ(sizes.size(), parameters.size());
  ASSERT_EQ(sizes[0], 4);
  const int n = cost.num_residuals();
  std::vector<std::vector<double>> blocks;
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> jacobians;
  std::vector<double*> jacobian_pointers;
  for (size_t b = 0; b < sizes.size(); ++b) {
    blocks.emplace_back(parameters[b], parameters[b] + sizes[b]);
    jacobians.emplace_back(n, sizes[b]);
  }
  for (auto& J : jacobians) jacobian_pointers.push_back(J.data());
  Eigen::VectorXd residual(n);
  ASSERT_TRUE(cost.Evaluate(parameters.data(), residual.data(), jacobian_pointers.data()));
  for (size_t b = 0; b < sizes.size(); ++b) {
    for (int j = 0; j < sizes[b]; ++j) {
      const Eigen::VectorXd numeric = NumericalColumn(cost, blocks, static_cast<int>(b), j, nullptr);
      const Eigen::VectorXd automatic = jacobians[b].col(j);
      EXPECT_LT((numeric - automatic).norm(), 1e-6 * std::max(1.0, automatic.norm()))
          << "block " << b << " column " << j << ": " << automatic.transpose() << " vs " << numeric.transpose();
    }
  }
  Eigen::Matrix<double, 4, 3, Eigen::RowMajor> plus_jacobian;
  ASSERT_TRUE(quaternion.PlusJacobian(parameters[0], plus_jacobian.data()));
  const Eigen::MatrixXd local = jacobians[0] * plus_jacobian;
  for (int j = 0; j < 3; ++j) {
    const Eigen::VectorXd numeric = NumericalColumn(cost, blocks, 0, j, &quaternion);
    EXPECT_LT((numeric - local.col(j)).norm(), 1e-6 * std::max(1.0, local.col(j).norm()))
        << "tangent column " << j << ": " << local.col(j).transpose() << " vs " << numeric.transpose();
  }
}

TEST(StereoReprojection, ResidualIsPixelAndVirtualRightErrorOverSigma) {
  const Pose T_c_w = Pose::Exp((Pose::Vector6() << 0.1, -0.2, 0.3, 0.05, -0.1, 0.2).finished());
  const Eigen::Vector3d p_c(0.3, -0.2, 2.5), p_w = T_c_w.Inverse() * p_c;
  const double u = kIntrinsics.fx * 0.3 / 2.5 + kIntrinsics.cx, v = kIntrinsics.fy * -0.2 / 2.5 + kIntrinsics.cy;
  const double u_right = u - kIntrinsics.baseline_fx / 2.5;
  const Eigen::Vector3d observed(u + 1.0, v - 2.0, u_right + 0.5);
  const auto block = Block(T_c_w);
  double r[3];
  StereoReprojection(observed, kIntrinsics, 0.5)(block.data(), block.data() + 4, p_w.data(), r);
  EXPECT_NEAR(r[0], 0.5, 1e-9);
  EXPECT_NEAR(r[1], -1.0, 1e-9);
  EXPECT_NEAR(r[2], 0.25, 1e-9);
  double m[2];
  MonoReprojection(observed.head<2>(), kIntrinsics, 0.5)(block.data(), block.data() + 4, p_w.data(), m);
  EXPECT_NEAR(m[0], 0.5, 1e-9);
  EXPECT_NEAR(m[1], -1.0, 1e-9);
}

TEST(StereoReprojection, JacobiansMatchNumericalDerivatives) {
  std::mt19937_64 rng(6);
  std::normal_distribution<double> pixel(0.0, 3.0);
  const ceres::EigenQuaternionManifold quaternion;
  for (int trial = 0; trial < 50; ++trial) {
    const Sample s = RandomSample(rng);
    const auto block = Block(s.T_c_w);
    const Eigen::Vector3d observed(300.0 + pixel(rng), 200.0 + pixel(rng), 280.0 + pixel(rng));
    const std::unique_ptr<ceres::CostFunction> cost(StereoReprojection::Create(observed, kIntrinsics, 1.0 / 1.2));
    ExpectJacobiansMatch(*cost, quaternion, {block.data(), block.data() + 4, s.p_w.data()});
  }
}

TEST(MonoReprojection, JacobiansMatchNumericalDerivatives) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> pixel(0.0, 3.0);
  const ceres::EigenQuaternionManifold quaternion;
  for (int trial = 0; trial < 50; ++trial) {
    const Sample s = RandomSample(rng);
    const auto block = Block(s.T_c_w);
    const Eigen::Vector2d observed(300.0 + pixel(rng), 200.0 + pixel(rng));
    const std::unique_ptr<ceres::CostFunction> cost(MonoReprojection::Create(observed, kIntrinsics, 1.0 / 1.44));
    ExpectJacobiansMatch(*cost, quaternion, {block.data(), block.data() + 4, s.p_w.data()});
  }
}

TEST(FixedPoint, JacobiansMatchNumericalDerivativesAndTheFreePointResidual) {
  std::mt19937_64 rng(8);
  std::normal_distribution<double> pixel(0.0, 3.0);
  const ceres::EigenQuaternionManifold quaternion;
  for (int trial = 0; trial < 50; ++trial) {
    const Sample s = RandomSample(rng);
    const auto block = Block(s.T_c_w);
    const Eigen::Vector3d observed(300.0 + pixel(rng), 200.0 + pixel(rng), 280.0 + pixel(rng));
    const StereoReprojection stereo(observed, kIntrinsics, 1.0);
    const MonoReprojection mono(observed.head<2>(), kIntrinsics, 1.0);
    const std::unique_ptr<ceres::CostFunction> fixed_stereo(FixedPoint<StereoReprojection, 3>::Create(stereo, s.p_w));
    const std::unique_ptr<ceres::CostFunction> fixed_mono(FixedPoint<MonoReprojection, 2>::Create(mono, s.p_w));
    ExpectJacobiansMatch(*fixed_stereo, quaternion, {block.data(), block.data() + 4});
    ExpectJacobiansMatch(*fixed_mono, quaternion, {block.data(), block.data() + 4});

    // Holding the point fixed changes nothing of the residual itself.
    const double* parameters[] = {block.data(), block.data() + 4};
    double fixed_r[3], free_r[3];
    ASSERT_TRUE(fixed_stereo->Evaluate(parameters, fixed_r, nullptr));
    stereo(block.data(), block.data() + 4, s.p_w.data(), free_r);
    for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(fixed_r[i], free_r[i]);
  }
}

}  // namespace
}  // namespace bimslam::slam
