#include "bimslam/bench/eval.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "bimslam/bench/runner.h"
#include "bimslam/core/input_error.h"
#include "support/test_support.h"

namespace bimslam::bench {
namespace {

// A 20 s figure-of-eight at 30 Hz with turning orientation: not degenerate for alignment.
StampedTrajectory Figure8() {
  StampedTrajectory t;
  for (int i = 0; i < 600; ++i) {
    const double s = i / 30.0;
    const Eigen::Vector3d p(2.0 * std::sin(0.3 * s), std::sin(0.6 * s), 0.3 * std::sin(0.2 * s));
    const Eigen::Quaterniond q(Eigen::AngleAxisd(0.3 * s, Eigen::Vector3d::UnitZ()));
    t.push_back({static_cast<std::int64_t>(std::llround(s * 1e9)), Pose(q, p)});
  }
  return t;
}

StampedTrajectory Transformed(const StampedTrajectory& t, const Pose& T) {
  StampedTrajectory out;
  for (const StampedPose& p : t) out.push_back({p.t_ns, T * p.T_w_c});
  return out;
}

TEST(Ate, ZeroForItselfAndForARigidlyMovedCopyOnceAligned) {
  const StampedTrajectory gt = Figure8();
  EXPECT_LT(ComputeAte(gt, gt).stats.rmse, 1e-12);
  Pose::Vector6 xi;
  xi << 3.0, -1.0, 0.5, 0.2, -0.4, 1.3;
  const StampedTrajectory moved = Transformed(gt, Pose::Exp(xi));
  const AteResult aligned = ComputeAte(gt, moved, Alignment::kSe3);
  EXPECT_LT(aligned.stats.rmse, 1e-9);
  EXPECT_TRUE((aligned.T_reference_estimate * Pose::Exp(xi)).IsApprox(Pose::Identity(), 1e-9, 1e-9));
  // Without alignment, a pure shift of 0.25 m is an error of exactly 0.25 m everywhere.
  const StampedTrajectory shifted = Transformed(gt, Pose(Eigen::Quaterniond::Identity(), {0.0, 0.15, 0.2}));
  const AteResult raw = ComputeAte(gt, shifted, Alignment::kNone);
  EXPECT_NEAR(raw.stats.rmse, 0.25, 1e-12);
  EXPECT_NEAR(raw.stats.min, 0.25, 1e-12);
  EXPECT_EQ(raw.errors_m.size(), gt.size());
}

TEST(Ate, RmseOfAKnownErrorPattern) {
  const StampedTrajectory gt = Figure8();
  StampedTrajectory noisy = gt;
  // +-1 cm alternating along z: RMSE 1 cm exactly without alignment.
  for (size_t i = 0; i < noisy.size(); ++i) {
    noisy[i].T_w_c =
        Pose(noisy[i].T_w_c.quaternion(), noisy[i].T_w_c.translation() + Eigen::Vector3d(0, 0, i % 2 ? 0.01 : -0.01));
  }
  const AteResult r = ComputeAte(gt, noisy, Alignment::kNone);
  EXPECT_NEAR(r.stats.rmse, 0.01, 1e-12);
  EXPECT_NEAR(r.stats.std, 0.0, 1e-9);
  // The alignment can only lower it, and by little: the pattern is orthogonal to rigid motions.
  const AteResult a = ComputeAte(gt, noisy, Alignment::kSe3);
  EXPECT_LE(a.stats.rmse, 0.01 + 1e-12);
  EXPECT_GT(a.stats.rmse, 0.0099);
}

TEST(Association, WithinTheTimeLimitOnly) {
  const StampedTrajectory gt = Figure8();
  StampedTrajectory late = gt;
  for (StampedPose& p : late) p.t_ns += 5000000;  // 5 ms
  EXPECT_EQ(AssociateByTime(gt, late, 0.01).reference.size(), gt.size());
  for (StampedPose& p : late) p.t_ns += 10000000;  // 15 ms
  EXPECT_EQ(AssociateByTime(gt, late, 0.01).reference.size(), 0u);
  EXPECT_THROW(ComputeAte(gt, late), InputError);
  // The shorter trajectory drives the association (as in evo).
  const StampedTrajectory sparse(gt.begin(), gt.begin() + 10);
  const Association a = AssociateByTime(gt, sparse);
  EXPECT_EQ(a.reference.size(), 10u);
  EXPECT_EQ(a.reference[9], 9u);
  EXPECT_EQ(a.estimate[9], 9u);
}

TEST(Rpe, PerMetreMeasuresDrift) {
  const StampedTrajectory gt = Figure8();
  // An estimate whose steps are 2 % too long: 0.02 m of error per metre travelled (for
  // straight-ish segments; the figure of eight bends a little within a metre).
  StampedTrajectory long_steps = gt;
  for (StampedPose& p : long_steps) p.T_w_c = Pose(p.T_w_c.quaternion(), 1.02 * p.T_w_c.translation());
  const ErrorStats rpe = ComputeRpe(gt, long_steps, 1.0, RpeUnit::kMetres);
  EXPECT_NEAR(rpe.median, 0.02, 0.002);
  EXPECT_LT(ComputeRpe(gt, gt, 1.0, RpeUnit::kMetres).max, 1e-12);
  const ErrorStats per_second = ComputeRpe(gt, long_steps, 1.0, RpeUnit::kSeconds);
  EXPECT_GT(per_second.count, 500u);
  EXPECT_THROW(ComputeRpe(gt, gt, 1000.0, RpeUnit::kMetres), InputError);
}

TEST(TrackedFraction, CountsAndCaps) {
  EXPECT_DOUBLE_EQ(TrackedFraction(45, 90), 0.5);
  EXPECT_DOUBLE_EQ(TrackedFraction(100, 90), 1.0);
  EXPECT_DOUBLE_EQ(TrackedFraction(0, 0), 0.0);
}

// Horn's closed-form absolute orientation with unit quaternions (JOSA A 4(4), 1987): an
// independent check of the Umeyama alignment and of the association on real files.
double HornAte(const StampedTrajectory& ref, const StampedTrajectory& est, const Association& a) {
  const size_t n = a.reference.size();
  Eigen::Vector3d mr = Eigen::Vector3d::Zero(), me = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    mr += ref[a.reference[i]].T_w_c.translation() / n;
    me += est[a.estimate[i]].T_w_c.translation() / n;
  }
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    S += (est[a.estimate[i]].T_w_c.translation() - me) * (ref[a.reference[i]].T_w_c.translation() - mr).transpose();
  }
  Eigen::Matrix4d N;
  N << S(0, 0) + S(1, 1) + S(2, 2), S(1, 2) - S(2, 1), S(2, 0) - S(0, 2), S(0, 1) - S(1, 0), S(1, 2) - S(2, 1),
      S(0, 0) - S(1, 1) - S(2, 2), S(0, 1) + S(1, 0), S(2, 0) + S(0, 2), S(2, 0) - S(0, 2), S(0, 1) + S(1, 0),
      -S(0, 0) + S(1, 1) - S(2, 2), S(1, 2) + S(2, 1), S(0, 1) - S(1, 0), S(2, 0) + S(0, 2), S(1, 2) + S(2, 1),
      -S(0, 0) - S(1, 1) + S(2, 2);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> solver(N);
  const Eigen::Vector4d v = solver.eigenvectors().col(3);
  const Eigen::Matrix3d R = Eigen::Quaterniond(v(0), v(1), v(2), v(3)).normalized().toRotationMatrix();
  const Eigen::Vector3d t = mr - R * me;
  double sum2 = 0.0;
  for (size_t i = 0; i < n; ++i) {
    sum2 += (R * est[a.estimate[i]].T_w_c.translation() + t - ref[a.reference[i]].T_w_c.translation()).squaredNorm();
  }
  return std::sqrt(sum2 / n);
}

TEST(Ate, SharedFreiburg1XyzAgreesWithHornsMethod) {
  const std::string gt_path = bimslam::testing::SharedData("trajectories/freiburg1_xyz-groundtruth.txt");
  const std::string est_path = bimslam::testing::SharedData("trajectories/freiburg1_xyz-rgbdslam.txt");
  BIMSLAM_REQUIRE_SHARED(gt_path);
  BIMSLAM_REQUIRE_SHARED(est_path);
  const StampedTrajectory gt = ReadTumTrajectory(gt_path), est = ReadTumTrajectory(est_path);
  const AteResult ate = ComputeAte(gt, est);
  EXPECT_GT(ate.stats.count, 700u);
  EXPECT_NEAR(ate.stats.rmse, HornAte(gt, est, AssociateByTime(gt, est)), 1e-9);
  // RGBD-SLAM on fr1/xyz: about a centimetre and a half (the TUM benchmark's order of magnitude).
  EXPECT_GT(ate.stats.rmse, 0.005);
  EXPECT_LT(ate.stats.rmse, 0.03);
}

// A run in two maps (a loss between them): each map is the truth moved rigidly, by a different
// transform. Each map by itself is exact; the whole run, aligned once, is not.
TEST(AtePerMap, EachMapAlignedByItself) {
  const StampedTrajectory truth = Figure8();
  const Pose T1(Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(0.5, 0, 0));
  const Pose T2(Eigen::Quaterniond(Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(0, 1, 0));
  std::vector<slam::FrameReport> reports(truth.size());
  StampedTrajectory estimate;
  for (size_t i = 0; i < truth.size(); ++i) {
    slam::FrameReport& r = reports[i];
    r.t_ns = truth[i].t_ns;
    r.status = i == 0     ? slam::TrackStatus::kInitialised
               : i < 200  ? slam::TrackStatus::kTracked
               : i < 230  ? slam::TrackStatus::kLost
               : i == 230 ? slam::TrackStatus::kNewMap
                          : slam::TrackStatus::kTracked;
    if (i == 100) r.status = slam::TrackStatus::kLost;  // lost and found again within the first map
    if (slam::IsTracked(r.status)) estimate.push_back({r.t_ns, (i < 200 ? T1 : T2) * truth[i].T_w_c});
  }
  const std::vector<MapAte> maps = AtePerMap(reports, truth, estimate);
  ASSERT_EQ(maps.size(), 2u);
  EXPECT_EQ(maps[0].poses, 199u);
  EXPECT_EQ(maps[1].poses, 370u);
  EXPECT_DOUBLE_EQ(maps[0].start_s, 0.0);
  EXPECT_NEAR(maps[1].start_s, 230 / 30.0, 1e-9);
  EXPECT_NEAR(maps[0].end_s, 199 / 30.0, 1e-9);
  for (const MapAte& m : maps) EXPECT_LT(m.rmse_m, 1e-9);
  EXPECT_GT(ComputeAte(truth, estimate).stats.rmse, 0.1);
  ASSERT_TRUE(WithinMapsRmse(maps));
  EXPECT_LT(*WithinMapsRmse(maps), 1e-9);
  // Pose-weighted: 10 poses at 1 cm and 30 at 2 cm.
  EXPECT_NEAR(*WithinMapsRmse({{0, 1, 10, 0.01}, {1, 2, 30, 0.02}}), std::sqrt((10 * 1e-4 + 30 * 4e-4) / 40), 1e-12);
  EXPECT_FALSE(WithinMapsRmse({}));
}

}  // namespace
}  // namespace bimslam::bench
