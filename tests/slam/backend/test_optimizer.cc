// Pose-only optimisation and local bundle adjustment on synthetic correspondences: exact
// without noise, within the estimate's own covariance with noise, outliers flagged by chi-square;
// the shared points' information on a relative keyframe pose against the two-view estimate's
// scatter.
#include "backend/optimizer.h"

#include "backend/plane_factor.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <map>
#include <memory>
#include <optional>
#include <random>

namespace bimslam::slam {
namespace {

const PinholeIntrinsics kIntrinsics{615.0, 615.0, 319.5, 239.5, 0.075 * 615.0};

// What a keypoint at octave 0 would measure of p_w from T_c_w, plus N(0, sigma) pixel noise.
Measurement Measure(const Pose& T_c_w, const Eigen::Vector3d& p_w, bool stereo, double sigma, std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0.0, 1.0);
  const Eigen::Vector3d p_c = T_c_w * p_w;
  Measurement m;
  const Eigen::Vector2d uv(kIntrinsics.fx * p_c.x() / p_c.z() + kIntrinsics.cx,
                           kIntrinsics.fy * p_c.y() / p_c.z() + kIntrinsics.cy);
  m.uv = uv + sigma * Eigen::Vector2d(noise(rng), noise(rng));
  // Independent noise on u_r, as the whitened residual assumes.
  if (stereo) m.u_right = uv.x() - kIntrinsics.baseline_fx / p_c.z() + sigma * noise(rng);
  m.octave = 0;
  return m;
}

// A point 1-5 m in front of the camera, within the image.
Eigen::Vector3d PointInView(const Pose& T_c_w, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0), depth(1.0, 5.0);
  const double z = depth(rng);
  return T_c_w.Inverse() * Eigen::Vector3d(0.45 * z * unit(rng), 0.35 * z * unit(rng), z);
}

Pose Perturbed(const Pose& T, double metres, double radians, std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0.0, 1.0);
  Pose::Vector6 xi;
  for (int i = 0; i < 3; ++i) xi[i] = metres / std::sqrt(3.0) * noise(rng);
  for (int i = 3; i < 6; ++i) xi[i] = radians / std::sqrt(3.0) * noise(rng);
  return Pose::Exp(xi) * T;
}

// The tangent-space error of `estimate` against `truth` as Ceres' EigenQuaternionManifold sees
// T_c_w: delta with q_est = [cos|delta|, sin|delta| delta/|delta|] q_true (half the rotation
// vector: the manifold's Plus rotates by 2|delta|), then the translation difference.
Eigen::Matrix<double, 6, 1> TangentError(const Pose& estimate, const Pose& truth) {
  const Eigen::AngleAxisd aa(estimate.quaternion() * truth.quaternion().inverse());
  Eigen::Matrix<double, 6, 1> e;
  e << 0.5 * aa.angle() * aa.axis(), estimate.translation() - truth.translation();
  return e;
}

// The Gauss-Newton information (J^T J, whitened) of the pose from the observations, in the
// tangent space [rotation delta, translation]: the inverse is the estimate's covariance.
Eigen::Matrix<double, 6, 6> PoseInformation(const Pose& T_c_w, const std::vector<PoseObservation>& observations) {
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  const Eigen::Quaterniond& q = T_c_w.quaternion();
  double block[7] = {
      q.x(), q.y(), q.z(), q.w(), T_c_w.translation().x(), T_c_w.translation().y(), T_c_w.translation().z()};
  const ceres::EigenQuaternionManifold manifold;
  Eigen::Matrix<double, 4, 3, Eigen::RowMajor> plus_jacobian;
  manifold.PlusJacobian(block, plus_jacobian.data());
  for (const PoseObservation& o : observations) {
    const bool stereo = o.measurement.u_right >= 0.0;
    std::unique_ptr<ceres::CostFunction> cost(
        stereo
            ? FixedPoint<StereoReprojection, 3>::Create(
                  StereoReprojection(Eigen::Vector3d(o.measurement.uv.x(), o.measurement.uv.y(), o.measurement.u_right),
                                     kIntrinsics, 1.0),
                  o.p_w)
            : FixedPoint<MonoReprojection, 2>::Create(MonoReprojection(o.measurement.uv, kIntrinsics, 1.0), o.p_w));
    const int n = stereo ? 3 : 2;
    double residual[3];
    const double* parameters[] = {block, block + 4};
    // Ceres writes row-major Jacobians, n rows by the block's ambient size.
    Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor> jq(n, 4);
    Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> jt(n, 3);
    double* jacobians[] = {jq.data(), jt.data()};
    EXPECT_TRUE(cost->Evaluate(parameters, residual, jacobians));
    Eigen::Matrix<double, Eigen::Dynamic, 6> J(n, 6);
    J << jq * plus_jacobian, jt;
    information += J.transpose() * J;
  }
  return information;
}

struct PoseScene {
  Pose truth;
  std::vector<PoseObservation> observations;
};

PoseScene MakePoseScene(int n, double sigma, std::mt19937_64& rng) {
  PoseScene s;
  s.truth = Pose::Exp((Pose::Vector6() << 0.3, -0.1, 1.2, 0.2, -0.4, 0.1).finished());
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p_w = PointInView(s.truth, rng);
    s.observations.push_back({p_w, Measure(s.truth, p_w, i % 4 != 0, sigma, rng)});  // a quarter without depth
  }
  return s;
}

TEST(OptimizePose, RecoversAPerturbedPoseExactlyWithoutNoise) {
  std::mt19937_64 rng(11);
  const PoseScene s = MakePoseScene(200, 0.0, rng);
  const ScalePyramid pyramid(8, 1.2);
  for (int trial = 0; trial < 10; ++trial) {
    const Pose initial = Perturbed(s.truth, 0.10, 0.05, rng);
    const PoseOptimization result = OptimizePose(initial, s.observations, kIntrinsics, pyramid);
    EXPECT_TRUE(result.T_c_w.IsApprox(s.truth, 1e-6, 1e-7)) << result.T_c_w << " vs " << s.truth;
    EXPECT_EQ(result.inliers, 200);
  }
}

TEST(OptimizePose, WithPixelNoiseLiesWithinItsCovariance) {
  std::mt19937_64 rng(12);
  const ScalePyramid pyramid(8, 1.2);
  int within = 0;
  constexpr int kTrials = 20;
  for (int trial = 0; trial < kTrials; ++trial) {
    const PoseScene s = MakePoseScene(150, 1.0, rng);
    const PoseOptimization result =
        OptimizePose(Perturbed(s.truth, 0.05, 0.03, rng), s.observations, kIntrinsics, pyramid);
    // With 1 px noise the estimate's error e has covariance (J^T J)^-1: e^T (J^T J) e follows a
    // chi-square with 6 degrees of freedom. 16.81 is its 99 % quantile.
    const Eigen::Matrix<double, 6, 1> e = TangentError(result.T_c_w, s.truth);
    const double mahalanobis2 = e.transpose() * PoseInformation(s.truth, s.observations) * e;
    within += mahalanobis2 < 16.81;
    // And in plain units: a few millimetres and tenths of a milliradian here, never centimetres.
    EXPECT_LT(e.tail<3>().norm(), 0.05);
    // Observations with noise alone fail the 95 % gate about 5 % of the time.
    EXPECT_GT(result.inliers, 0.85 * 150);
  }
  // 99 % per trial: all 20 (p = 0.82) or 19 (p = 0.16); fewer than 18 is a bug (p < 0.001).
  EXPECT_GE(within, kTrials - 2);
}

TEST(OptimizePose, RejectsInjectedOutliersByChiSquare) {
  std::mt19937_64 rng(13);
  const ScalePyramid pyramid(8, 1.2);
  PoseScene s = MakePoseScene(200, 1.0, rng);
  const std::vector<PoseObservation> good = s.observations;
  std::uniform_real_distribution<double> offset(20.0, 60.0), sign(-1.0, 1.0);
  std::vector<bool> injected(s.observations.size(), false);
  for (size_t i = 0; i < s.observations.size(); i += 7) {  // ~14 % outliers, 20-60 px off
    Measurement& m = s.observations[i].measurement;
    const Eigen::Vector2d shift(sign(rng) > 0 ? offset(rng) : -offset(rng), sign(rng) > 0 ? offset(rng) : -offset(rng));
    m.uv += shift;
    if (m.u_right >= 0.0) m.u_right += shift.x();
    injected[i] = true;
  }
  const PoseOptimization result =
      OptimizePose(Perturbed(s.truth, 0.05, 0.03, rng), s.observations, kIntrinsics, pyramid);
  int good_inliers = 0, good_count = 0;
  for (size_t i = 0; i < s.observations.size(); ++i) {
    if (injected[i]) {
      EXPECT_FALSE(result.inlier[i]) << "outlier " << i << " kept";
    } else {
      ++good_count;
      good_inliers += result.inlier[i];
    }
  }
  EXPECT_GT(good_inliers, 0.85 * good_count);
  // The outliers did not pull the pose: it is as good as from the clean observations alone.
  const Eigen::Matrix<double, 6, 1> e = TangentError(result.T_c_w, s.truth);
  EXPECT_LT(e.transpose() * PoseInformation(s.truth, good) * e, 16.81);
}

// Four keyframes looking at the same points from a few decimetres apart.
struct BundleScene {
  std::map<KeyFrameId, Pose> truth;
  std::map<PointId, Eigen::Vector3d> points;
  BundleProblem problem;
};

BundleScene MakeBundleScene(std::mt19937_64& rng) {
  BundleScene s;
  for (KeyFrameId k = 0; k < 4; ++k) {
    s.truth[k] = Pose::Exp((Pose::Vector6() << 0.15 * k, 0.02 * k, 0.05 * k, 0.0, 0.03 * k, 0.0).finished());
  }
  for (PointId p = 0; p < 120; ++p) s.points[p] = PointInView(s.truth[0], rng);
  for (const auto& [k, T] : s.truth) {
    for (const auto& [p, p_w] : s.points) {
      if ((T * p_w).z() <= 0.5) continue;
      s.problem.observations.push_back({k, p, Measure(T, p_w, (p + k) % 3 != 0, 0.0, rng)});
    }
  }
  for (const auto& [k, T] : s.truth) s.problem.T_c_w[k] = k == 0 ? T : Perturbed(T, 0.03, 0.01, rng);
  std::normal_distribution<double> noise(0.0, 0.03);
  for (const auto& [p, p_w] : s.points) s.problem.p_w[p] = p_w + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  return s;
}

double TotalChi2(const std::map<KeyFrameId, Pose>& poses, const std::map<PointId, Eigen::Vector3d>& points,
                 const BundleProblem& problem) {
  double sum = 0.0;
  for (const auto& o : problem.observations) {
    const Pose& T = poses.at(o.keyframe);
    const Eigen::Quaterniond& q = T.quaternion();
    const double block[7] = {q.x(), q.y(), q.z(), q.w(), T.translation().x(), T.translation().y(), T.translation().z()};
    double r[3] = {0.0, 0.0, 0.0};
    if (o.measurement.u_right >= 0.0) {
      StereoReprojection(Eigen::Vector3d(o.measurement.uv.x(), o.measurement.uv.y(), o.measurement.u_right),
                         kIntrinsics, 1.0)(block, block + 4, points.at(o.point).data(), r);
    } else {
      MonoReprojection(o.measurement.uv, kIntrinsics, 1.0)(block, block + 4, points.at(o.point).data(), r);
    }
    sum += r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
  }
  return sum;
}

TEST(SolveBundle, ConvergesToTheTruthAndKeepsFixedKeyframesFixed) {
  std::mt19937_64 rng(21);
  BundleScene s = MakeBundleScene(rng);
  s.problem.fixed = {0};
  const ScalePyramid pyramid(8, 1.2);
  const double before = TotalChi2(s.problem.T_c_w, s.problem.p_w, s.problem);
  const BundleResult result = SolveBundle(s.problem, kIntrinsics, pyramid, BundleSettings{});
  ASSERT_TRUE(result.usable);
  // Only the free keyframes come back; the fixed one is not an output at all.
  EXPECT_EQ(result.T_c_w.size(), 3u);
  EXPECT_FALSE(result.T_c_w.count(0));
  std::map<KeyFrameId, Pose> after_poses = result.T_c_w;
  after_poses[0] = s.problem.T_c_w.at(0);
  const double after = TotalChi2(after_poses, result.p_w, s.problem);
  EXPECT_LT(after, 1e-6 * before) << before << " -> " << after;
  // Noise-free stereo fixes scale, and keyframe 0 fixes the gauge: the solution is the truth.
  for (const auto& [k, T] : result.T_c_w) EXPECT_TRUE(T.IsApprox(s.truth.at(k), 1e-5, 1e-6)) << k;
  for (const auto& [p, p_w] : result.p_w) EXPECT_LT((p_w - s.points.at(p)).norm(), 1e-4) << p;
  for (bool outlier : result.outlier) EXPECT_FALSE(outlier);
}

TEST(SolveBundle, HoldsEveryFixedKeyframeAndTheOldestWithoutAny) {
  std::mt19937_64 rng(22);
  BundleScene s = MakeBundleScene(rng);
  s.problem.fixed = {0, 2};
  const ScalePyramid pyramid(8, 1.2);
  const BundleResult two = SolveBundle(s.problem, kIntrinsics, pyramid, BundleSettings{});
  ASSERT_TRUE(two.usable);
  EXPECT_EQ(two.T_c_w.size(), 2u);
  EXPECT_TRUE(two.T_c_w.count(1) && two.T_c_w.count(3));
  s.problem.fixed.clear();
  const BundleResult none = SolveBundle(s.problem, kIntrinsics, pyramid, BundleSettings{});
  EXPECT_EQ(none.T_c_w.size(), 3u);
  EXPECT_FALSE(none.T_c_w.count(0));
}

TEST(SolveBundle, FlagsInjectedOutliers) {
  std::mt19937_64 rng(23);
  BundleScene s = MakeBundleScene(rng);
  s.problem.fixed = {0};
  std::vector<bool> injected(s.problem.observations.size(), false);
  for (size_t i = 5; i < s.problem.observations.size(); i += 23) {
    s.problem.observations[i].measurement.uv += Eigen::Vector2d(25.0, -30.0);
    if (s.problem.observations[i].measurement.u_right >= 0.0) s.problem.observations[i].measurement.u_right += 25.0;
    injected[i] = true;
  }
  const ScalePyramid pyramid(8, 1.2);
  const BundleResult result = SolveBundle(s.problem, kIntrinsics, pyramid, BundleSettings{});
  ASSERT_TRUE(result.usable);
  ASSERT_EQ(result.outlier.size(), injected.size());
  int false_alarms = 0;
  for (size_t i = 0; i < injected.size(); ++i) {
    if (injected[i]) {
      EXPECT_TRUE(result.outlier[i]) << i;
    } else {
      false_alarms += result.outlier[i];
    }
  }
  EXPECT_EQ(false_alarms, 0);  // noise-free: every clean observation fits exactly
  for (const auto& [k, T] : result.T_c_w) EXPECT_TRUE(T.IsApprox(s.truth.at(k), 1e-4, 1e-5)) << k;
}

// A local BA after a wrong constraint (a false loop, a wall matched to the wrong face) can drag
// keyframes metres off while their points stay with the rest of the map; most of the
// observations the map explained are then outliers. Such a solution is refused, not applied.
// Here each free keyframe sees a wall of its own 1 m from where the (BIM-held) wall is, each in
// a different direction, so the points cannot follow them all: they stay with the fixed
// keyframe, and the free keyframes' observations (three quarters) are lost.
TEST(SolveBundle, RefusesASolutionThatDisownsMostOfWhatTheMapExplained) {
  std::mt19937_64 rng(25);
  const ScalePyramid pyramid(8, 1.2);
  const std::array<Plane, 3> walls = {Plane(Eigen::Vector3d::UnitX(), -2.0), Plane(-Eigen::Vector3d::UnitX(), -2.5),
                                      Plane(Eigen::Vector3d::UnitY(), -3.0)};
  const auto solve = [&](double offset_m) {
    BundleScene s = MakeBundleScene(rng);
    s.problem.fixed = {0};
    s.problem.T_c_w = s.truth;  // the map explains every observation at the start
    s.problem.p_w = s.points;
    for (WallId w = 0; w < 3; ++w) {
      const KeyFrameId k = w + 1;
      s.problem.walls.emplace(w, walls[w]);
      PlaneObservation o;
      o.plane_c = Plane(walls[w].normal(), walls[w].d() - offset_m).Transformed(s.truth.at(k));
      o.covariance = Eigen::Vector3d(1e-10, 1e-10, 1e-10).asDiagonal();  // a constraint that wins
      s.problem.wall_observations.push_back({k, w, o});
      s.problem.bim_targets.emplace(w, std::make_pair(walls[w], 1e5));
    }
    BundleSettings settings;
    settings.bim_huber = 1e9;
    return std::make_pair(s, SolveBundle(s.problem, kIntrinsics, pyramid, settings));
  };
  // Consistent walls: an ordinary solve, usable, at the truth.
  const auto [consistent, kept] = solve(0.0);
  ASSERT_TRUE(kept.usable);
  EXPECT_FALSE(kept.refused);
  for (const auto& [k, T] : kept.T_c_w) EXPECT_TRUE(T.IsApprox(consistent.truth.at(k), 1e-4, 1e-5)) << k;
  // Walls 1 m off: the solution would keep only the fixed keyframe's quarter; it is refused.
  const auto [wrong, refused] = solve(1.0);
  EXPECT_TRUE(refused.refused);
  EXPECT_FALSE(refused.usable);
  // The refusal is the solution's own verdict: under it, fewer than half are still explained.
  ASSERT_EQ(refused.outlier.size(), wrong.problem.observations.size());
  const auto lost = std::count(refused.outlier.begin(), refused.outlier.end(), true);
  EXPECT_GT(2 * lost, static_cast<long>(refused.outlier.size()));
}

// Deterministic mode's promise reaches into the solver: the same problem gives the same bits
// wherever the heap happens to place the solver's blocks. Ceres orders the blocks of an
// elimination group by address, so keyframes and walls sharing a group would come out in
// whichever order their storage happened to take, changing the Schur complement's summation
// order and the last bits of the solution. The heap is left in a different state before each
// solve (live blocks of the sizes the solver asks for, every other one freed).
TEST(SolveBundle, GivesTheSameBitsWhereverTheHeapPutsItsBlocks) {
  std::mt19937_64 rng(24);
  BundleScene s = MakeBundleScene(rng);
  s.problem.fixed = {0};
  for (auto& o : s.problem.observations)
    o.measurement.uv += Eigen::Vector2d(0.7, -0.4) * ((o.point * 7 + o.keyframe) % 5 - 2);
  // Three walls seen by every keyframe (a little off), the first matched to a BIM face.
  const std::array<Plane, 3> walls = {Plane(Eigen::Vector3d::UnitZ(), -4.0), Plane(Eigen::Vector3d::UnitX(), -2.0),
                                      Plane(-Eigen::Vector3d::UnitX(), -2.5)};
  for (WallId w = 0; w < 3; ++w) {
    s.problem.walls.emplace(w, walls[w].Oplus(Eigen::Vector3d(0.01, -0.02, 0.03)));
    for (const auto& [k, T] : s.truth) {
      PlaneObservation o;
      o.plane_c = walls[w].Transformed(T).Oplus(Eigen::Vector3d(0.002 * k, -0.001 * w, 0.004));
      o.covariance = Eigen::Vector3d(1e-4, 1e-4, 4e-4).asDiagonal();
      s.problem.wall_observations.push_back({k, w, o});
    }
  }
  s.problem.bim_targets.emplace(0, std::make_pair(walls[0].Oplus(Eigen::Vector3d(0.0, 0.0, 0.02)), 10.0));
  const ScalePyramid pyramid(8, 1.2);
  BundleSettings settings;
  settings.threads = 1;
  std::optional<BundleResult> first;
  std::vector<std::unique_ptr<char[]>> live;
  for (int trial = 0; trial < 12; ++trial) {
    for (int i = 0; i < 4 + 3 * trial; ++i)
      live.emplace_back(new char[static_cast<size_t>(32 + 56 * (i % 9) + 32 * trial)]);
    for (size_t i = trial % 2; i < live.size(); i += 2) live[i].reset();
    const BundleResult r = SolveBundle(s.problem, kIntrinsics, pyramid, settings);
    ASSERT_TRUE(r.usable);
    if (!first) {
      first = r;
      continue;
    }
    for (const auto& [k, T] : first->T_c_w) {
      EXPECT_EQ(T.quaternion().coeffs(), r.T_c_w.at(k).quaternion().coeffs())
          << "trial " << trial << ", keyframe " << k;
      EXPECT_EQ(T.translation(), r.T_c_w.at(k).translation()) << "trial " << trial << ", keyframe " << k;
    }
    for (const auto& [w, plane] : first->walls) {
      EXPECT_EQ(plane.normal(), r.walls.at(w).normal()) << "trial " << trial << ", wall " << w;
      EXPECT_EQ(plane.d(), r.walls.at(w).d()) << "trial " << trial << ", wall " << w;
    }
    for (const auto& [p, p_w] : first->p_w) EXPECT_EQ(p_w, r.p_w.at(p)) << "trial " << trial << ", point " << p;
  }
}

// Two keyframes 0.3 m apart, turned a little, sharing points 1-5 m away (a quarter without
// depth); the first at the origin.
struct TwoViewScene {
  Pose T_i_w, T_j_w;
  std::vector<Eigen::Vector3d> points;
};

TwoViewScene MakeTwoViewScene(int n, std::mt19937_64& rng) {
  TwoViewScene s;
  s.T_j_w = Pose::Exp((Pose::Vector6() << -0.3, 0.02, 0.05, 0.01, 0.08, -0.02).finished());
  while (static_cast<int>(s.points.size()) < n) {
    const Eigen::Vector3d p_w = PointInView(s.T_i_w, rng);
    if ((s.T_j_w * p_w).z() > 0.5) s.points.push_back(p_w);
  }
  return s;
}

// The RelativePoseResidual error (unwhitened) of an estimate of T_j_w against the truth, T_i_w
// the same in both.
Eigen::Matrix<double, 6, 1> RelativeError(const Pose& T_i_w, const Pose& T_j_true, const Pose& T_j_estimate) {
  const RelativePoseResidual residual(T_i_w * T_j_true.Inverse(), Eigen::Matrix<double, 6, 6>::Identity());
  const auto block = [](const Pose& T) {
    const Eigen::Quaterniond& q = T.quaternion();
    return std::array<double, 7>{
        q.x(), q.y(), q.z(), q.w(), T.translation().x(), T.translation().y(), T.translation().z()};
  };
  const std::array<double, 7> i = block(T_i_w), j = block(T_j_estimate);
  Eigen::Matrix<double, 6, 1> e;
  residual(i.data(), i.data() + 4, j.data(), j.data() + 4, e.data());
  return e;
}

TEST(RelativePoseInformation, IsTheInverseCovarianceOfTheTwoViewEstimate) {
  // Two-view bundle adjustments (first keyframe held, 1 px noise on every measurement): the
  // error of the estimated relative pose, whitened by the information, is chi-square with 6
  // degrees of freedom, so its mean over the trials is 6 (standard error sqrt(12 / trials)).
  std::mt19937_64 rng(31);
  const ScalePyramid pyramid(8, 1.2);
  const TwoViewScene s = MakeTwoViewScene(60, rng);
  std::vector<SharedPoint> shared;
  for (size_t p = 0; p < s.points.size(); ++p) {
    const bool stereo = p % 4 != 0;
    shared.push_back({s.points[p], Measure(s.T_i_w, s.points[p], stereo, 0.0, rng),
                      Measure(s.T_j_w, s.points[p], stereo, 0.0, rng)});
  }
  const Eigen::Matrix<double, 6, 6> information =
      RelativePoseInformation(s.T_i_w, s.T_j_w, shared, kIntrinsics, pyramid);
  constexpr int kTrials = 120;
  double sum = 0.0;
  int within = 0;
  std::normal_distribution<double> noise(0.0, 0.03);
  for (int trial = 0; trial < kTrials; ++trial) {
    BundleProblem problem;
    problem.T_c_w = {{0, s.T_i_w}, {1, Perturbed(s.T_j_w, 0.02, 0.01, rng)}};
    problem.fixed = {0};
    for (size_t p = 0; p < s.points.size(); ++p) {
      const bool stereo = p % 4 != 0;
      problem.p_w[p] = s.points[p] + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      problem.observations.push_back({0, static_cast<PointId>(p), Measure(s.T_i_w, s.points[p], stereo, 1.0, rng)});
      problem.observations.push_back({1, static_cast<PointId>(p), Measure(s.T_j_w, s.points[p], stereo, 1.0, rng)});
    }
    const BundleResult result = SolveBundle(problem, kIntrinsics, pyramid, BundleSettings{});
    ASSERT_TRUE(result.usable);
    const Eigen::Matrix<double, 6, 1> e = RelativeError(s.T_i_w, s.T_j_w, result.T_c_w.at(1));
    const double chi2 = e.transpose() * information * e;
    sum += chi2;
    within += chi2 < 16.81;  // the 99 % quantile
  }
  // The bundle's chi-square gate drops a few clean measurements, which widens the scatter a
  // little; an information off by a factor of two would be 3 or 12.
  EXPECT_NEAR(sum / kTrials, 6.0, 4.0 * std::sqrt(12.0 / kTrials));
  EXPECT_GE(within, 0.95 * kTrials);
}

TEST(RelativePoseInformation, SplitsAMeasurementByItsWeightAndIgnoresUnfixedPoints) {
  std::mt19937_64 rng(32);
  const ScalePyramid pyramid(8, 1.2);
  const TwoViewScene s = MakeTwoViewScene(30, rng);
  std::vector<SharedPoint> full, halved;
  for (const Eigen::Vector3d& p : s.points) {
    full.push_back({p, Measure(s.T_i_w, p, true, 0.0, rng), Measure(s.T_j_w, p, true, 0.0, rng)});
    halved.push_back(full.back());
    halved.back().weight_i = halved.back().weight_j = 0.5;
  }
  const Eigen::Matrix<double, 6, 6> H = RelativePoseInformation(s.T_i_w, s.T_j_w, full, kIntrinsics, pyramid);
  EXPECT_TRUE(H.isApprox(H.transpose(), 1e-9));
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eigen(H);
  EXPECT_GT(eigen.eigenvalues().minCoeff(), 0.0);
  EXPECT_TRUE((0.5 * H).isApprox(RelativePoseInformation(s.T_i_w, s.T_j_w, halved, kIntrinsics, pyramid), 1e-9));
  // Two views from the same centre without depth do not fix a point: nothing is learnt.
  const Pose turned = Pose::Exp((Pose::Vector6() << 0.0, 0.0, 0.0, 0.0, 0.05, 0.0).finished());
  const SharedPoint unfixed{s.points[0], Measure(s.T_i_w, s.points[0], false, 0.0, rng),
                            Measure(turned, s.points[0], false, 0.0, rng)};
  EXPECT_TRUE(RelativePoseInformation(s.T_i_w, turned, {unfixed}, kIntrinsics, pyramid).isZero(1e-9));
}

}  // namespace
}  // namespace bimslam::slam
