// Local mapping for each new keyframe: culling of recent points seldom found, new points by
// triangulation with covisible keyframes, fusion of duplicate points, local bundle adjustment
// over the covisible window, and culling of redundant keyframes.
#pragma once

#include <memory>
#include <mutex>
#include <vector>

#include "backend/optimizer.h"
#include "backend/reprojection.h"
#include "bimslam/slam/map.h"
#include "bim/bim_state.h"
#include "bimslam/slam/options.h"

namespace bimslam::slam {

// The tracking's prior on a relative keyframe pose in the structural optimisation, under the
// information of the points the two keyframes share: it alone holds a pair whose points are
// too few or degenerate, and it grows across a dead-reckoned gap.
inline constexpr double kStructurePriorSigmaT = 0.01;                                  // m
inline constexpr double kStructurePriorSigmaR = 0.5 * 3.14159265358979323846 / 180.0;  // rad

// The structural optimisation's relative-pose factors: each keyframe to its best covisible
// ones, its parent and the keyframe before it, each pair once, at their current relative pose,
// with the information of the points the pair shares plus the prior.
std::vector<StructureProblem::Edge> StructureEdges(const Map& map, const PinholeIntrinsics& intrinsics,
                                                   const ScalePyramid& pyramid);

// The relative pose T_i_j a link holds (kf_i the earlier keyframe): the current one, but for a
// keyframe started across a gap from kf_i (KeyFrame::gap_link), what was measured then.
Pose LinkMeasurement(const KeyFrame& kf_i, const KeyFrame& kf_j);

// Fuses points into keyframe `target`: each point projected there, matched by descriptor near
// its projection at its predicted scale, becomes an observation of the keypoint, or replaces
// (or is replaced by) the point the keypoint already has. Returns the points fused.
int FusePointsInto(KeyFrameId target, const std::vector<PointId>& points, Map& map, const PinholeIntrinsics& intrinsics,
                   const ScalePyramid& pyramid);

struct MappingStats {
  double local_ba_ms = 0.0;   // of the last call
  double structure_ms = 0.0;  // of the structural optimisation, when it ran (walls mode)
  bool structure_ran = false;
  bool new_bim_matches = false;
  bool local_ba_refused = false;  // its solution was refused (BundleResult::refused): the map kept
  double total_ms = 0.0;
  int points_created = 0, points_culled = 0, keyframes_culled = 0;
};

class LocalMapper {
 public:
  LocalMapper(const MappingOptions& options, const WallsOptions& walls, const PinholeIntrinsics& intrinsics,
              const ScalePyramid& pyramid, double close_depth_m, int solver_threads);

  // Every step for keyframe `kf`; takes `mutex` for each touch of the map and releases it while
  // the bundle adjustment solves. A keyframe that is gone (new map) is skipped.
  MappingStats Process(KeyFrameId kf, Map& map, std::mutex& mutex);
  // Forgets the points it was watching and tells the BIM state of the new map (call with the
  // map's mutex held, when the map is cleared).
  void Reset() {
    recent_points_.clear();
    if (bim_) bim_->NewMap();
  }
  // The BIM mode: the prior to align to and match against (before the first keyframe).
  void SetBimPrior(const BimOptions& options, const bim::Model& prior) {
    bim_ = std::make_unique<BimState>(options, prior, walls_.associate_distance_m);
  }
  const BimState* bim() const { return bim_.get(); }
  // The structural optimisation (walls mode) over the whole map, with the BIM's anchors; run
  // straight after a loop correction so that BIM-matched walls hold the map. Returns its ms.
  double RunStructuralOptimisation(Map& map, std::mutex& mutex) { return StructuralOptimisation(map, mutex); }

 private:
  void CullRecentPoints(KeyFrameId kf, Map& map, MappingStats* stats);
  void Triangulate(KeyFrameId kf, Map& map, MappingStats* stats);
  void Fuse(KeyFrameId kf, Map& map);
  int FuseInto(KeyFrameId target, const std::vector<PointId>& points, Map& map) const;
  void CullKeyFrames(KeyFrameId kf, Map& map, MappingStats* stats);
  double LocalBundleAdjustment(KeyFrameId kf, Map& map, std::mutex& mutex, MappingStats* stats);
  double StructuralOptimisation(Map& map, std::mutex& mutex);

  MappingOptions options_;
  WallsOptions walls_;
  int keyframes_processed_ = 0;
  PinholeIntrinsics intrinsics_;
  ScalePyramid pyramid_;
  double close_depth_m_;
  int solver_threads_;
  std::vector<PointId> recent_points_;
  std::unique_ptr<BimState> bim_;
};

}  // namespace bimslam::slam
