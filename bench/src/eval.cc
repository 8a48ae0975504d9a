#include "bimslam/bench/eval.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "bimslam/core/input_error.h"

namespace bimslam::bench {

Association AssociateByTime(const StampedTrajectory& reference, const StampedTrajectory& estimate,
                            double max_difference_s) {
  // As evo: iterate over the shorter trajectory, take the nearest stamp of the longer one.
  const bool estimate_longer = estimate.size() > reference.size();
  const StampedTrajectory& shorter = estimate_longer ? reference : estimate;
  const StampedTrajectory& longer = estimate_longer ? estimate : reference;
  const auto max_ns = static_cast<std::int64_t>(std::llround(max_difference_s * 1e9));
  Association a;
  for (size_t i = 0; i < shorter.size(); ++i) {
    const std::int64_t t = shorter[i].t_ns;
    const auto it = std::lower_bound(longer.begin(), longer.end(), t,
                                     [](const StampedPose& p, std::int64_t x) { return p.t_ns < x; });
    size_t best = longer.size();
    std::int64_t gap = max_ns + 1;
    for (auto c : {it, it == longer.begin() ? it : std::prev(it)}) {
      if (c == longer.end()) continue;
      const std::int64_t g = std::llabs(c->t_ns - t);
      // Ties go to the earlier stamp, as numpy's argmin does.
      if (g < gap || (g == gap && static_cast<size_t>(c - longer.begin()) < best)) {
        gap = g;
        best = static_cast<size_t>(c - longer.begin());
      }
    }
    if (best == longer.size()) continue;
    (estimate_longer ? a.reference : a.estimate).push_back(i);
    (estimate_longer ? a.estimate : a.reference).push_back(best);
  }
  return a;
}

ErrorStats Statistics(std::vector<double> e) {
  ErrorStats s;
  s.count = e.size();
  if (e.empty()) return s;
  const double n = static_cast<double>(e.size());
  double sum = 0.0, sum2 = 0.0;
  for (double x : e) {
    sum += x;
    sum2 += x * x;
  }
  s.mean = sum / n;
  s.rmse = std::sqrt(sum2 / n);
  double spread = 0.0;  // two passes: no cancellation for tight distributions
  for (double x : e) spread += (x - s.mean) * (x - s.mean);
  s.std = std::sqrt(spread / n);
  std::sort(e.begin(), e.end());
  s.min = e.front();
  s.max = e.back();
  s.median = e.size() % 2 ? e[e.size() / 2] : 0.5 * (e[e.size() / 2 - 1] + e[e.size() / 2]);
  return s;
}

AteResult ComputeAte(const StampedTrajectory& reference, const StampedTrajectory& estimate, Alignment alignment,
                     double max_difference_s) {
  const Association a = AssociateByTime(reference, estimate, max_difference_s);
  const size_t n = a.reference.size();
  if (n < (alignment == Alignment::kSe3 ? 3u : 1u)) {
    throw InputError("trajectories", "only " + std::to_string(n) + " poses match in time (within " +
                                         std::to_string(max_difference_s) + " s)");
  }
  Eigen::Matrix3Xd ref(3, n), est(3, n);
  for (size_t i = 0; i < n; ++i) {
    ref.col(i) = reference[a.reference[i]].T_w_c.translation();
    est.col(i) = estimate[a.estimate[i]].T_w_c.translation();
  }
  AteResult result;
  if (alignment == Alignment::kSe3) {
    const Eigen::Matrix4d T = Eigen::umeyama(est, ref, false);
    result.T_reference_estimate = Pose(Eigen::Matrix3d(T.topLeftCorner<3, 3>()), T.topRightCorner<3, 1>());
  }
  for (size_t i = 0; i < n; ++i) {
    result.t_ns.push_back(reference[a.reference[i]].t_ns);
    result.errors_m.push_back((result.T_reference_estimate * Eigen::Vector3d(est.col(i)) - ref.col(i)).norm());
  }
  result.stats = Statistics(result.errors_m);
  return result;
}

ErrorStats ComputeRpe(const StampedTrajectory& reference, const StampedTrajectory& estimate, double delta, RpeUnit unit,
                      double max_difference_s) {
  const Association a = AssociateByTime(reference, estimate, max_difference_s);
  std::vector<Pose> ref, est;
  std::vector<double> along;  // metres travelled or seconds, from the first matched pose
  for (size_t i = 0; i < a.reference.size(); ++i) {
    ref.push_back(reference[a.reference[i]].T_w_c);
    est.push_back(estimate[a.estimate[i]].T_w_c);
    if (unit == RpeUnit::kSeconds) {
      along.push_back((reference[a.reference[i]].t_ns - reference[a.reference[0]].t_ns) * 1e-9);
    } else {
      along.push_back(i == 0 ? 0.0 : along.back() + (ref[i].translation() - ref[i - 1].translation()).norm());
    }
  }
  // For each pose, the first later pose at least `delta` further on; error per unit of delta.
  std::vector<double> errors;
  size_t j = 0;
  for (size_t i = 0; i < ref.size(); ++i) {
    j = std::max(j, i + 1);
    while (j < ref.size() && along[j] - along[i] < delta) ++j;
    if (j >= ref.size()) break;
    const Pose d_ref = ref[i].Inverse() * ref[j], d_est = est[i].Inverse() * est[j];
    errors.push_back((d_ref.Inverse() * d_est).translation().norm() / (along[j] - along[i]));
  }
  if (errors.empty()) throw InputError("trajectories", "too short for a relative error over " + std::to_string(delta));
  return Statistics(errors);
}

double TrackedFraction(size_t estimated_poses, size_t frames) {
  return frames == 0 ? 0.0 : std::min(1.0, static_cast<double>(estimated_poses) / frames);
}

}  // namespace bimslam::bench
