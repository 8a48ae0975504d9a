#include "loop/geometric_check.h"

#include <Eigen/Geometry>
#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

#include "require.h"

namespace bimslam::slam {
namespace {

Pose Umeyama(const std::vector<PointPair>& pairs, const std::vector<int>& use) {
  Eigen::Matrix3Xd a(3, use.size()), b(3, use.size());
  for (size_t k = 0; k < use.size(); ++k) {
    a.col(static_cast<Eigen::Index>(k)) = pairs[use[k]].p_a;
    b.col(static_cast<Eigen::Index>(k)) = pairs[use[k]].p_b;
  }
  const Eigen::Matrix4d T = Eigen::umeyama(a, b, false);
  return Pose(Eigen::Matrix3d(T.topLeftCorner<3, 3>()), Eigen::Vector3d(T.topRightCorner<3, 1>()));
}

double TriangleArea(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2) {
  return 0.5 * (p1 - p0).cross(p2 - p0).norm();
}

// Gauss-Newton on sum_i e_i^T (C_b + R C_a R^T)^-1 e_i, e_i = p_b - (R p_a + t), over the
// inliers, the covariance held at each step's rotation; the update is t += v, R = exp(w) R.
Pose RefineWeighted(const std::vector<PointPair>& pairs, const std::vector<bool>& inlier,
                    const std::vector<Eigen::Matrix3d>& cov_a, const std::vector<Eigen::Matrix3d>& cov_b,
                    const Pose& T_b_a, int steps) {
  Eigen::Matrix3d R = T_b_a.rotation();
  Eigen::Vector3d t = T_b_a.translation();
  for (int step = 0; step < steps; ++step) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (size_t i = 0; i < pairs.size(); ++i) {
      if (!inlier[i]) continue;
      const Eigen::Vector3d q = R * pairs[i].p_a;
      const Eigen::Vector3d e = pairs[i].p_b - (q + t);
      const Eigen::Matrix3d W = (cov_b[i] + R * cov_a[i] * R.transpose()).inverse();
      Eigen::Matrix<double, 3, 6> J;  // d(R p_a + t) / d(v, w)
      J << Eigen::Matrix3d::Identity(), -Hat(q);
      H += J.transpose() * W * J;
      g += J.transpose() * W * e;
    }
    const Eigen::Matrix<double, 6, 1> delta = H.ldlt().solve(g);
    if (!delta.allFinite()) break;
    t += delta.head<3>();
    const Eigen::Vector3d w = delta.tail<3>();
    if (w.norm() > 0.0) R = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * R;
    if (delta.norm() < 1e-10) break;
  }
  return Pose(R, t);
}

struct Classified {
  int inliers = 0;
  double cost = 0.0;  // sum of the inliers' squared Mahalanobis distances
};

}  // namespace

std::vector<std::string> GeometricCheckOptions::Validate() const {
  std::vector<std::string> p;
  Require(depth_noise_at_1m > 0.0, "depth_noise_at_1m", "> 0", depth_noise_at_1m, &p);
  Require(depth_unit_m >= 0.0, "depth_unit_m", ">= 0", depth_unit_m, &p);
  Require(chi2_threshold > 0.0, "chi2_threshold", "> 0", chi2_threshold, &p);
  Require(min_inliers >= 3, "min_inliers", ">= 3", min_inliers, &p);
  Require(max_iterations >= 1, "max_iterations", ">= 1", max_iterations, &p);
  Require(confidence > 0.0 && confidence < 1.0, "confidence", "in (0, 1)", confidence, &p);
  Require(min_sample_area_m2 >= 0.0, "min_sample_area_m2", ">= 0", min_sample_area_m2, &p);
  Require(refinements >= 0, "refinements", ">= 0", refinements, &p);
  return p;
}

Eigen::Matrix3d PointCovariance(const Eigen::Vector3d& p_c, double focal_px, double pixel_sigma,
                                const GeometricCheckOptions& options) {
  // p = z (x_n, y_n, 1): a pixel step moves it by z / f across the ray, a depth step by p / z.
  const double z = p_c.z();
  const double lateral = pixel_sigma * z / focal_px;
  const double sigma_z2 =
      std::pow(options.depth_noise_at_1m * z * z, 2) + options.depth_unit_m * options.depth_unit_m / 12.0;
  const Eigen::Vector3d ray = p_c / z;
  Eigen::Matrix3d covariance = sigma_z2 * ray * ray.transpose();
  covariance(0, 0) += lateral * lateral;
  covariance(1, 1) += lateral * lateral;
  return covariance;
}

GeometricCheckResult CheckLoopGeometry(const std::vector<PointPair>& pairs, double focal_px,
                                       const GeometricCheckOptions& options) {
  if (const auto problems = options.Validate(); !problems.empty()) {
    std::string all;
    for (const auto& p : problems) all += (all.empty() ? "" : "; ") + p;
    throw std::invalid_argument("geometric check options: " + all);
  }
  if (!(focal_px > 0.0)) throw std::invalid_argument("geometric check: focal_px must be > 0");
  const int n = static_cast<int>(pairs.size());
  GeometricCheckResult out;
  out.inlier.assign(n, false);
  if (n < std::max(3, options.min_inliers)) return out;  // kTooFewPairs

  std::vector<Eigen::Matrix3d> cov_a(n), cov_b(n);
  for (int i = 0; i < n; ++i) {
    cov_a[i] = PointCovariance(pairs[i].p_a, focal_px, pairs[i].pixel_sigma_a, options);
    cov_b[i] = PointCovariance(pairs[i].p_b, focal_px, pairs[i].pixel_sigma_b, options);
  }
  const auto classify = [&](const Pose& T_b_a, std::vector<bool>* inlier) {
    Classified c;
    const Eigen::Matrix3d R = T_b_a.rotation();
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d e = pairs[i].p_b - T_b_a * pairs[i].p_a;
      const Eigen::Matrix3d covariance = cov_b[i] + R * cov_a[i] * R.transpose();
      const double d2 = e.dot(covariance.inverse() * e);
      const bool in = d2 <= options.chi2_threshold;
      if (inlier) (*inlier)[i] = in;
      if (in) {
        ++c.inliers;
        c.cost += d2;
      }
    }
    return c;
  };

  std::mt19937_64 rng(options.seed);
  Classified best;
  Pose best_T;
  int needed = options.max_iterations;
  std::vector<int> sample(3);
  for (int it = 0; it < needed && it < options.max_iterations; ++it) {
    out.iterations = it + 1;
    sample[0] = static_cast<int>(rng() % n);
    do sample[1] = static_cast<int>(rng() % n);
    while (sample[1] == sample[0]);
    do sample[2] = static_cast<int>(rng() % n);
    while (sample[2] == sample[0] || sample[2] == sample[1]);
    const PointPair &s0 = pairs[sample[0]], &s1 = pairs[sample[1]], &s2 = pairs[sample[2]];
    if (TriangleArea(s0.p_a, s1.p_a, s2.p_a) < options.min_sample_area_m2 ||
        TriangleArea(s0.p_b, s1.p_b, s2.p_b) < options.min_sample_area_m2) {
      continue;
    }
    const Pose T = Umeyama(pairs, sample);
    const Classified c = classify(T, nullptr);
    if (c.inliers > best.inliers || (c.inliers == best.inliers && c.inliers > 0 && c.cost < best.cost)) {
      best = c;
      best_T = T;
      // Draws needed to see an all-inlier sample with the given confidence.
      const double w = static_cast<double>(best.inliers) / n;
      const double miss = 1.0 - w * w * w;
      if (miss <= 0.0) {
        needed = it + 1;
      } else {
        needed = static_cast<int>(
            std::min<double>(options.max_iterations, std::ceil(std::log(1.0 - options.confidence) / std::log(miss))));
      }
    }
  }
  if (best.inliers < 3) {
    out.status = GeometricCheckStatus::kTooFewInliers;
    return out;
  }

  // Refit on the inliers until the set stops changing.
  std::vector<bool> inlier(n);
  classify(best_T, &inlier);
  for (int r = 0; r < options.refinements; ++r) {
    std::vector<int> use;
    for (int i = 0; i < n; ++i) {
      if (inlier[i]) use.push_back(i);
    }
    if (use.size() < 3) break;
    const Pose T = Umeyama(pairs, use);
    std::vector<bool> next(n);
    const Classified c = classify(T, &next);
    if (c.inliers < best.inliers) break;  // the refit lost support: keep the sample's motion
    best = c;
    best_T = T;
    const bool same = next == inlier;
    inlier = next;
    if (same) break;
  }
  // umeyama weighs every pair alike, while a far point's depth is many times noisier than a
  // near one's: a few Gauss-Newton steps on the inliers' Mahalanobis distances give the
  // maximum-likelihood motion, then the inliers are classified by it.
  const Pose refined = RefineWeighted(pairs, inlier, cov_a, cov_b, best_T, options.refinements);
  std::vector<bool> refined_inlier(n);
  const Classified c = classify(refined, &refined_inlier);
  if (c.inliers >= best.inliers) {
    best = c;
    best_T = refined;
    inlier = refined_inlier;
  }
  out.T_b_a = best_T;
  out.inliers = best.inliers;
  out.inlier = inlier;
  out.status =
      out.inliers >= options.min_inliers ? GeometricCheckStatus::kAccepted : GeometricCheckStatus::kTooFewInliers;
  return out;
}

}  // namespace bimslam::slam
