// Trajectory scoring, compatible with evo (Grupp, "evo: Python package for the evaluation of
// odometry and SLAM", 2017): timestamp association as evo's `associate_trajectories` does it
// (each stamp of the shorter trajectory to the nearest of the longer, within max_difference),
// SE(3) Umeyama alignment of the estimate onto the reference (evo's `-a`), translation errors.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bimslam/core/pose.h"
#include "bimslam/core/trajectory_io.h"

namespace bimslam::bench {

struct Association {
  std::vector<size_t> reference, estimate;  // matched indices, same length
};
Association AssociateByTime(const StampedTrajectory& reference, const StampedTrajectory& estimate,
                            double max_difference_s = 0.01);

struct ErrorStats {
  double rmse = 0.0, mean = 0.0, median = 0.0, std = 0.0, min = 0.0, max = 0.0;
  size_t count = 0;
};
ErrorStats Statistics(std::vector<double> errors);

struct AteResult {
  ErrorStats stats;
  Pose T_reference_estimate;       // the alignment applied (identity without alignment)
  std::vector<std::int64_t> t_ns;  // per matched pose
  std::vector<double> errors_m;    // translation error per matched pose (ATE over time)
};

enum class Alignment { kSe3, kNone };

// Absolute trajectory error. kSe3 aligns the estimate with Umeyama (no scale); kNone scores it
// as it is, for runs that place themselves in the reference (BIM) frame. Throws InputError when
// fewer than 3 poses match (2 for kNone... at least 1).
AteResult ComputeAte(const StampedTrajectory& reference, const StampedTrajectory& estimate,
                     Alignment alignment = Alignment::kSe3, double max_difference_s = 0.01);

// Relative translation error between pose pairs `delta` apart: in metres travelled along the
// reference (error per metre) or in seconds (error per second).
enum class RpeUnit { kMetres, kSeconds };
ErrorStats ComputeRpe(const StampedTrajectory& reference, const StampedTrajectory& estimate, double delta, RpeUnit unit,
                      double max_difference_s = 0.01);

// Fraction of `frames` that have an estimated pose; below 0.5 a run counts as failed.
double TrackedFraction(size_t estimated_poses, size_t frames);

}  // namespace bimslam::bench
