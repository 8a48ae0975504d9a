// Map accuracy: the distance from every map point to the nearest point of a reference cloud
// sampled on wall surfaces, either the as-built wall faces of a scene (what was really there) or
// the as-planned faces of the BIM (the paper's metric: "the RMSE between the reconstructed point
// cloud and the reference BIM point cloud"). Sampling is a regular grid in each face's plane, so
// the same inputs give the same cloud and a point on a face is at most spacing/sqrt(2) from the
// nearest sample.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bimslam/bench/eval.h"
#include "bimslam/bim/model.h"
#include "bimslam/core/pose.h"
#include "bimslam/scenes/scene.h"

namespace bimslam::bench {

struct SurfaceSampling {
  // Grid step on each surface (m): the density is 1 / spacing_m^2 points per square metre.
  double spacing_m = 0.02;
  // As-built scenes: also sample the wall ends, tops and opening reveals (label face 0), not
  // only the two faces.
  bool include_wall_edges = false;
  std::vector<std::string> Validate() const;
};

// Points on the triangles of the scene's wall surfaces (semantic class wall, face +1 or -1),
// in the scene's (world) frame.
std::vector<Eigen::Vector3d> SampleAsBuiltWalls(const scenes::Scene& scene, const SurfaceSampling& sampling = {});

// Points on both faces of every wall of the model, openings left out (the faces of the walls'
// solids, as bim::Wall::face defines them). Ends and tops are not sampled: a BIM face is what a
// camera in a room sees.
std::vector<Eigen::Vector3d> SampleBimWalls(const bim::Model& model, const SurfaceSampling& sampling = {});

// One reference cloud with its KD-tree, built once and queried for many maps.
class ReferenceCloud {
 public:
  explicit ReferenceCloud(std::vector<Eigen::Vector3d> points);
  ~ReferenceCloud();
  ReferenceCloud(ReferenceCloud&&) noexcept;
  ReferenceCloud& operator=(ReferenceCloud&&) noexcept;

  size_t size() const;
  const std::vector<Eigen::Vector3d>& points() const;
  // Distance from p to the nearest reference point (infinity when the cloud is empty).
  double NearestDistance(const Eigen::Vector3d& p) const;

 private:
  struct Tree;
  std::unique_ptr<Tree> tree_;
};

struct MapErrorOptions {
  // Points farther than this from the reference are outliers (clutter, furniture, noise) and
  // are left out of the statistics; nullopt counts every point.
  std::optional<double> max_distance_m;
  std::vector<std::string> Validate() const;
};

struct MapError {
  ErrorStats stats;              // nearest-neighbour distances of the counted points (m)
  size_t points = 0;             // map points given
  size_t inliers = 0;            // points within max_distance_m (all points without a limit)
  double inlier_fraction = 0.0;  // inliers / points (0 for an empty map)
  bool valid() const { return stats.count > 0; }
};

// Nearest-neighbour distance from each map point, moved by T_reference_map (e.g. the ATE's
// Umeyama alignment; identity for a map already in the reference frame), to the reference.
MapError ComputeMapError(const std::vector<Eigen::Vector3d>& map_points, const ReferenceCloud& reference,
                         const Pose& T_reference_map = Pose(), const MapErrorOptions& options = {});

// Both map scores of a run: against the as-planned BIM the scene was built from (scene.plan, the
// paper's metric) and against the as-built wall faces. T_world_map moves the map into the
// scene's frame (identity for a map already there).
struct MapScores {
  MapError bim, as_built;
};
MapScores ScoreMap(const std::vector<Eigen::Vector3d>& map_points, const scenes::Scene& scene,
                   const Pose& T_world_map = Pose(), const SurfaceSampling& sampling = {},
                   const MapErrorOptions& options = {});

}  // namespace bimslam::bench
