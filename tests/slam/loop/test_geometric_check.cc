// The loop candidates' geometric check on synthetic RGB-D matches drawn from the sensor model
// the check assumes (pixel noise across the ray, sigma_z = k z^2 along it): a true revisit is
// accepted and its motion recovered within the estimate's own uncertainty; a look-alike with
// the same image (pixels, hence descriptors) but another depth behind it is rejected.
#include "loop/geometric_check.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <cmath>
#include <random>

namespace bimslam::slam {
namespace {

// A D435 depth camera at 424x240.
constexpr double kFocal = 212.0, kCx = 212.0, kCy = 120.0;

Eigen::Vector3d Backproject(double u, double v, double z) {
  return {(u - kCx) / kFocal * z, (v - kCy) / kFocal * z, z};
}

Eigen::Vector3d Noisy(const Eigen::Vector3d& p, const GeometricCheckOptions& o, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Matrix3d L = PointCovariance(p, kFocal, 1.0, o).llt().matrixL();
  return p + L * Eigen::Vector3d(n(rng), n(rng), n(rng));
}

struct Pairs {
  std::vector<PointPair> pairs;
  std::vector<bool> true_inlier;
  double pair_sigma_rms = 0.0;  // RMS over inliers of sqrt(trace(covariance of the residual))
  double spread_rms = 0.0;      // RMS distance of the inliers from their centroid in camera a
  int inliers = 0;
};

const Pose kTrueT_b_a(Eigen::Quaterniond(Eigen::AngleAxisd(0.35, Eigen::Vector3d(0.2, 1.0, 0.1).normalized())),
                      Eigen::Vector3d(0.4, -0.1, 0.3));

// 150 keypoints of camera a at depths 0.8-3 m, 30 % of them mismatched to an unrelated point of
// camera b. depth_scale != 1: the look-alike, whose pixels are those of the true camera b (the
// same image) but whose depths are scaled (the room behind them is deeper).
Pairs MakePairs(std::uint64_t seed, double depth_scale) {
  const GeometricCheckOptions o;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 424.0), v(0.0, 240.0), z(0.8, 3.0), unit(0.0, 1.0);
  Pairs out;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  while (out.pairs.size() < 150) {
    const Eigen::Vector3d p_a = Backproject(u(rng), v(rng), z(rng));
    Eigen::Vector3d p_b = kTrueT_b_a * p_a;
    const double ub = kFocal * p_b.x() / p_b.z() + kCx, vb = kFocal * p_b.y() / p_b.z() + kCy;
    if (p_b.z() < 0.5 || ub < 0 || ub >= 424 || vb < 0 || vb >= 240) continue;  // out of camera b's view
    const bool inlier = unit(rng) > 0.3;
    if (!inlier) p_b = Backproject(u(rng), v(rng), z(rng));
    p_b *= depth_scale;  // along the ray: same pixel
    PointPair pair;
    pair.p_a = Noisy(p_a, o, rng);
    pair.p_b = Noisy(p_b, o, rng);
    out.pairs.push_back(pair);
    out.true_inlier.push_back(inlier);
    if (inlier) {
      const Eigen::Matrix3d R = kTrueT_b_a.rotation();
      const Eigen::Matrix3d cov =
          PointCovariance(p_b, kFocal, 1.0, o) + R * PointCovariance(p_a, kFocal, 1.0, o) * R.transpose();
      out.pair_sigma_rms += cov.trace();
      centroid += p_a;
      ++out.inliers;
    }
  }
  out.pair_sigma_rms = std::sqrt(out.pair_sigma_rms / out.inliers);
  centroid /= out.inliers;
  for (size_t i = 0; i < out.pairs.size(); ++i) {
    if (out.true_inlier[i]) out.spread_rms += (out.pairs[i].p_a - centroid).squaredNorm();
  }
  out.spread_rms = std::sqrt(out.spread_rms / out.inliers);
  return out;
}

TEST(GeometricCheck, AcceptsATrueRevisitAndRecoversItsMotion) {
  const Pairs p = MakePairs(5, 1.0);
  const GeometricCheckResult r = CheckLoopGeometry(p.pairs, kFocal, GeometricCheckOptions{});
  ASSERT_TRUE(r.accepted());
  // The chi-square bound keeps 99 % of the true pairs; a mismatch lands inside it by chance
  // only where it happens to fall within a few centimetres of the right place.
  EXPECT_GE(r.inliers, 0.95 * p.inliers);
  int false_inliers = 0;
  for (size_t i = 0; i < p.pairs.size(); ++i) false_inliers += r.inlier[i] && !p.true_inlier[i];
  EXPECT_LE(false_inliers, 2);
  // Least squares over n pairs of residual sigma s (RMS over the pairs): the translation within
  // s / sqrt(n), the rotation within s / (sqrt(n) spread), per axis and one sigma; 5 of them
  // bounds the 3-D error beyond 3 sigma (held over 40 seeds).
  const double n = p.inliers;
  const double tol_t = 5.0 * p.pair_sigma_rms / std::sqrt(n);
  const double tol_r = 5.0 * p.pair_sigma_rms / (std::sqrt(n) * p.spread_rms);
  EXPECT_TRUE(r.T_b_a.IsApprox(kTrueT_b_a, tol_t, tol_r))
      << r.T_b_a << " vs " << kTrueT_b_a << " (tolerances " << tol_t << " m, " << tol_r << " rad)";
}

TEST(GeometricCheck, RejectsALookAlikeWithOtherDepthBehindTheSameImage) {
  // Every pair of the true revisit, at 1.4 times the depth in camera b: the same pixels and
  // descriptors (any image-only check would pass it), a room 40 % deeper.
  const Pairs p = MakePairs(5, 1.4);
  const GeometricCheckOptions o;
  const GeometricCheckResult r = CheckLoopGeometry(p.pairs, kFocal, o);
  EXPECT_EQ(r.status, GeometricCheckStatus::kTooFewInliers);
  // No rigid motion explains more than a small patch: the scaling moves a point (s - 1) d away
  // from where a motion fitting a neighbour d away puts it, past the bound beyond ~0.1 m.
  EXPECT_LT(r.inliers, o.min_inliers / 2);
}

TEST(GeometricCheck, IsDeterministicAndRefusesTooFewPairs) {
  const Pairs p = MakePairs(6, 1.0);
  const GeometricCheckResult a = CheckLoopGeometry(p.pairs, kFocal, {}), b = CheckLoopGeometry(p.pairs, kFocal, {});
  EXPECT_EQ(a.inlier, b.inlier);
  EXPECT_TRUE(a.T_b_a.IsApprox(b.T_b_a, 0.0, 0.0));
  const std::vector<PointPair> few(p.pairs.begin(), p.pairs.begin() + 10);
  EXPECT_EQ(CheckLoopGeometry(few, kFocal, {}).status, GeometricCheckStatus::kTooFewPairs);
}

TEST(GeometricCheck, ThresholdFollowsTheDepthNoise) {
  // The bound widens with z^2 along the ray: 5 cm of depth error is an inlier at 3 m (sigma_z
  // 6.8 cm) and far out at 1 m (sigma_z 7.5 mm).
  const GeometricCheckOptions o;
  for (double z : {1.0, 3.0}) {
    const Eigen::Vector3d p(0.0, 0.0, z), e(0.0, 0.0, 0.05);
    const Eigen::Matrix3d cov = 2.0 * PointCovariance(p, kFocal, 1.0, o);
    const double d2 = e.dot(cov.inverse() * e);
    EXPECT_EQ(d2 <= o.chi2_threshold, z > 2.0) << z;
  }
}

}  // namespace
}  // namespace bimslam::slam
