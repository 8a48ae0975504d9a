#include "bimslam/bench/sequence.h"

#include <algorithm>
#include <cmath>

namespace bimslam::bench {

ViewModel ViewOf(const sim::SensorProfile& sensor) {
  ViewModel view;
  view.half_fov_rad = std::atan2(0.5 * sensor.colour.width, sensor.colour.fx);
  view.max_range_m = sensor.depth.dropout_start_m;
  return view;
}

SequenceStats DescribeSequence(const bim::Model& plan, const std::vector<scenes::Space>& spaces,
                               const sim::Trajectory& walk, const ViewModel& view, double min_view_s,
                               double min_space_s) {
  constexpr std::int64_t kStep = 250'000'000;  // ns
  StampedTrajectory poses;
  for (std::int64_t t = walk.start_ns(); t <= walk.end_ns(); t += kStep) poses.push_back({t, walk.PoseAt(t)});
  SequenceStats stats;
  stats.path_length_m = walk.PathLength();
  stats.duration_s = (walk.end_ns() - walk.start_ns()) * 1e-9;
  const std::vector<double> seen = FaceViewSeconds(plan, poses, view);
  for (size_t i = 0; i < plan.walls.size(); ++i) {
    if (std::max(seen[2 * i], seen[2 * i + 1]) >= min_view_s) stats.walls_in_view.push_back(plan.walls[i].id);
  }
  std::vector<double> inside(spaces.size(), 0.0);
  for (const StampedPose& p : poses) {
    const Eigen::Vector2d xy = p.T_w_c.translation().head<2>();
    for (size_t k = 0; k < spaces.size(); ++k) inside[k] += spaces[k].Contains(xy) ? kStep * 1e-9 : 0.0;
  }
  for (size_t k = 0; k < spaces.size(); ++k) {
    if (inside[k] < min_space_s) continue;
    stats.spaces.push_back(spaces[k].name);
    stats.area_m2 += spaces[k].Area();
  }
  return stats;
}

}  // namespace bimslam::bench
