// Keeping the map's walls: associating detected planes with map walls, starting new walls, and
// merging walls that prove to be the same.
#pragma once

#include <vector>

#include "bimslam/slam/map.h"
#include "bimslam/slam/walls.h"

namespace bimslam::slam {

// The map wall an observation seen from T_c_w belongs to (kNoId: none): same kind, normals
// within the angle, the observation's centroid within the distance of the wall's plane, and
// the segments overlapping or close along the wall.
WallId AssociateWall(const Map& map, const PlaneObservation& observation, const Pose& T_c_w,
                     const WallsOptions& options, const Eigen::Vector3d& up_w);

// Adds the keyframe's observations to the map walls (or as new walls), then merges walls that
// now satisfy the association test with each other. Returns the number of merges.
int InsertWallObservations(Map& map, KeyFrameId kf, const std::vector<PlaneObservation>& observations,
                           const WallsOptions& options, const Eigen::Vector3d& up_w);

}  // namespace bimslam::slam
