// The as-built versus as-planned comparison a site needs from the bim mode: for every BIM wall
// it matched, how far the wall as built stands from the plan (offset along the planned face's
// normal at the seen wall's centre, and the angle between them); for every BIM wall the camera
// had in view for a while and never saw, "not built?". Written as deviations.json and drawn on
// the plan.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "bimslam/bim/model.h"
#include "bimslam/bim/plan.h"
#include "bimslam/core/trajectory_io.h"
#include "bimslam/slam/bim_prior.h"
#include "bimslam/slam/system.h"

namespace bimslam::bench {

// What counts as "in view" of a BIM wall face from a camera pose, in the plan (2D, at eye
// height): sample points every 0.25 m along the face within the horizontal field of view, in
// range, the face turned towards the camera and no other wall of the model in between.
struct ViewModel {
  double half_fov_rad = 0.6;  // half the horizontal field of view
  double min_range_m = 0.3;
  double max_range_m = 4.0;   // where the depth is still good enough to detect a wall
  double min_length_m = 1.0;  // of the face in view for the pose to count
  std::vector<std::string> Validate() const;
};

// Seconds each face was in view along the poses (T_bim_c, BIM frame), index 2 i + (face > 0)
// for wall i of the model. A pose counts for the time to the next pose, at most 0.5 s (gaps
// between tracked stretches count nothing).
std::vector<double> FaceViewSeconds(const bim::Model& model, const StampedTrajectory& T_bim_c, const ViewModel& view);

struct WallDeviation {
  std::string bim_wall;
  // kSeen: not matched, but a map wall lies on one of its faces (the matcher gave that wall to a
  // coplanar neighbour, or its gates kept it out): built, as far as the map can tell.
  enum class Status { kMatched, kSeen, kNotBuilt, kNotInView } status = Status::kNotInView;
  int face = 0;  // the matched face, or the face most in view
  std::optional<slam::WallId> map_wall;
  std::optional<double> offset_m, angle_deg;  // matched walls: the as-built deviation
  double in_view_s = 0.0;                     // of that face
};
const char* ToString(WallDeviation::Status status);

// How a seen (map) wall stands against a planned face, both carried into the BIM frame: the
// offset along the face's normal at the seen wall's centre, and the angle between the normals.
struct AsBuilt {
  double offset_m = 0.0, angle_deg = 0.0;
};
AsBuilt AsBuiltDeviation(const slam::MapWall& seen, const Plane& planned_face, const Pose& T_bim_map);

// A map wall of the result with its own map's T_bim_map (slam::BimFrameOfMap, own alignment
// only); nullopt for a wall not in the result or whose map's alignment was never confirmed.
struct PlacedWall {
  const slam::MapWall* wall = nullptr;
  Pose T_bim_map;
};
std::optional<PlacedWall> WallInBimFrame(const slam::Result& result, slam::WallId id);

// One entry per wall of the prior, in its order. T_bim_c: the run's trajectory in the BIM frame
// (its maps with confirmed alignments); each map wall is placed by its own map's alignment;
// faces in view at least min_view_s with neither a match nor a map wall on either face of their
// wall (normal within validation_angle_deg and centre within validation_offset_m of the face's
// plane, the bim mode's validation gates from `gates`, and an overlap of at least 0.3 m along the
// wall) are "not built?".
std::vector<WallDeviation> Deviations(const slam::Result& result, const bim::Model& prior,
                                      const StampedTrajectory& T_bim_c, const ViewModel& view, double min_view_s = 2.0,
                                      const slam::BimOptions& gates = {});
std::string DeviationsJson(const std::vector<WallDeviation>& deviations);
// bim_matches.json: the alignment (with the rejected ones), each map's confirmed alignment,
// every match with its score, its wall's as-built deviation and the ends of the part of the
// wall the map saw (BIM frame), the revoked matches and the floor walls. init: the named walls.
std::string BimMatchesJson(const slam::Result& result, const bim::Model& prior, const std::vector<std::string>& init);
// Matched walls' seen segments (blue, with the offset in cm) and "not built?" walls (red).
std::vector<bim::PlanMark> DeviationMarks(const std::vector<WallDeviation>& deviations, const bim::Model& prior,
                                          const slam::Result& result);

}  // namespace bimslam::bench
