// overview.png: a 3D perspective view of one run, rendered off-screen with OSMesa (no display,
// no GPU): the as-built scene faded (ceiling left out), the BIM walls as outlined boxes, the map
// points, and trajectories as coloured polylines drawn over everything. The camera is placed
// automatically above the scene at an angle, as close as it can be with all content in view.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "bimslam/bim/model.h"
#include "bimslam/core/image.h"
#include "bimslam/core/pose.h"
#include "bimslam/core/trajectory_io.h"
#include "bimslam/scenes/scene.h"

namespace bimslam::bench {

struct OverviewPath {
  std::vector<Eigen::Vector3d> points;  // world frame
  Rgb8 colour;
  std::string label;  // for the legend
};

// A trajectory's camera positions, moved by T_world_trajectory (e.g. the ATE alignment).
OverviewPath TrajectoryPath(const StampedTrajectory& trajectory, const Pose& T_world_trajectory, const Rgb8& colour,
                            const std::string& label);

// What to draw; every part may be absent (a replay of a recording has no scene and no BIM).
struct OverviewContent {
  const scenes::Scene* scene = nullptr;
  const bim::Model* bim = nullptr;
  std::vector<Eigen::Vector3d> map_points;  // world frame
  std::vector<Rgb8> map_colours;            // empty, or one per map point
  std::vector<OverviewPath> paths;
  std::string title;
};

struct OverviewOptions {
  int width = 1280, height = 960;
  // The camera looks at the content from this direction (azimuth from +x, counter-clockwise,
  // and elevation above the horizon).
  double azimuth_rad = -2.2;
  double elevation_rad = 0.9;
  double vertical_fov_rad = 0.7;
  double scene_opacity = 0.22;  // of the as-built triangles
  int supersample = 2;          // rendered this many times larger, then averaged down
  std::vector<std::string> Validate() const;
};

// Throws std::runtime_error when OSMesa cannot make a context.
Image<Rgb8> RenderOverview(const OverviewContent& content, const OverviewOptions& options = {});
// As RenderOverview, written as PNG atomically; throws InputError naming the path when it cannot.
void WriteOverview(const OverviewContent& content, const std::string& path, const OverviewOptions& options = {});

}  // namespace bimslam::bench
