// Loop closure in the current map, run on each new keyframe after local mapping.
//
// Detection: the keyframe's descriptors are looked up in a place database of the map's
// keyframes, less its covisible ones and those younger than LoopOptions::min_age_s. A candidate
// counts only when the keyframes before it had candidates in its covisibility group (itself and
// its covisible keyframes) for LoopOptions::consistency keyframes in a row; it is then verified
// by 3-D to 3-D RANSAC on the two keyframes' keypoints with depth (geometric_check.h), and the
// correction it asks must look like drift (bounded by the path walked since the candidate),
// not like a jump to a look-alike room.
//
// Correction: a pose graph over every keyframe of the map (the parent and previous-keyframe
// links as they were measured, covisibility edges of at least min_covisibility_edge shared
// points, and the loop) spreads the loop's error along it, the map's first keyframe held
// fixed; each map point then moves with its reference keyframe's correction and each wall
// with the correction of the first keyframe that saw it; the loop keyframe's neighbourhood's
// points are fused into the current keyframe's neighbourhood, and the covisibility updated.
//
// Merging (LoopOptions::merge_maps): the maps a loss ended are kept whole (the atlas), their
// keyframes in a second place database. After the loop search, each keyframe is looked up
// there too; a candidate consistent over LoopOptions::consistency keyframes (its covisibility
// group in its own map) and verified by the same 3-D check, whose motion looks like drift over
// the path and the gaps between the two maps, has its whole map moved into the current map's
// frame and taken into it (Map::Absorb); the points of the two keyframes' neighbourhoods are
// fused across the weld, and from then on the map tracks, relocalises and closes loops in
// both. The current map keeps its frame, so the tracker's pose stays as it is.
//
// Locking: the map is touched only under the caller's mutex; the geometric check and the pose
// graph solve run unlocked, so tracking goes on meanwhile (keyframes and points made then move
// with the current keyframe's correction).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <vector>

#include "backend/reprojection.h"
#include "bimslam/slam/map.h"
#include "bimslam/slam/options.h"
#include "bimslam/slam/system.h"
#include "loop/geometric_check.h"
#include "loop/keyframe_database.h"

namespace bimslam::slam {

// How a loop moved the map: per keyframe, T_new_old maps a world point as the keyframe saw it
// before the correction to where it is after (p_new = T_new_old * p_old).
struct LoopCorrection {
  std::map<KeyFrameId, Pose> T_new_old;
  Pose fallback;  // for keyframes not in the graph (made meanwhile): the current keyframe's
  const Pose& Of(KeyFrameId kf) const {
    const auto it = T_new_old.find(kf);
    return it == T_new_old.end() ? fallback : it->second;
  }
};

// The maps a loss ended, by their index (FramePose::map); the current map is never among them.
using Atlas = std::map<int, Map>;

// A merge made: map `merged` (absorbed) moved into the current map's frame by T_current_merged.
struct MergeOutcome {
  int merged = -1;
  Pose T_current_merged;
};

class LoopCloser {
 public:
  LoopCloser(const LoopOptions& options, const PinholeIntrinsics& intrinsics, const ScalePyramid& pyramid,
             int solver_threads);

  // Looks for a loop at keyframe `kf` and corrects the map when one is accepted; returns
  // whether it did. `on_corrected` runs with `mutex` held right after the map moved (the
  // tracker moves its last pose with it).
  bool Process(KeyFrameId kf, Map& map, std::mutex& mutex,
               const std::function<void(const LoopCorrection&)>& on_corrected = {});
  // A new map: forgets the database and the consistency groups (call with the map's mutex held).
  void Reset();
  // The map about to be archived as `index`: its keyframes join the older maps' database (call
  // with the map's mutex held, before Reset and before the map is cleared).
  void Archive(const Map& map, int index);
  // Looks for a place of an older map at keyframe `kf` of the current map (index `current`) and
  // merges that map into it when one is accepted: `atlas` loses it. map_reach_m: per map index,
  // Result::map_reach_m so far. `on_merged` runs with `mutex` held right after the merge.
  std::optional<MergeOutcome> Merge(KeyFrameId kf, Map& map, int current, Atlas& atlas,
                                    const std::vector<double>& map_reach_m, std::mutex& mutex,
                                    const std::function<void(const MergeOutcome&)>& on_merged = {});
  // The counts and timings so far, and the accepted loops.
  LoopReport Report() const;

 private:
  struct Group {
    std::set<KeyFrameId> keyframes;
    int consistency = 0;
  };
  // A candidate and its descriptor pairs with the keyframe looked up, for the geometric check.
  struct Verification {
    PlaceCandidate candidate;
    std::vector<PointPair> pairs;
  };
  // A candidate the check accepted, with the check's result.
  struct Verified {
    PlaceCandidate candidate;
    GeometricCheckResult check;
  };
  // The candidates whose covisibility group (found through `keyframe`) continues a run of the
  // last keyframe's `groups` for LoopOptions::consistency keyframes; `groups` becomes this one's.
  std::vector<PlaceCandidate> ConsistentCandidates(
      const std::function<const KeyFrame*(const PlaceCandidate&)>& keyframe,
      const std::vector<PlaceCandidate>& candidates, std::vector<Group>* groups) const;
  // Whether a correction moving the keyframe moved_m and turning it turned_deg looks like the
  // drift of a walk of path_m (LoopOptions::max_drift_ratio and friends), plus reach_m.
  bool WithinDrift(double moved_m, double turned_deg, double path_m, double reach_m) const;
  // The merge's drift bound: as LooksLikeDrift over the path from the candidate (in map `old`)
  // to the current keyframe, through the maps between, plus the gaps' reach.
  bool MergeLooksLikeDrift(const Map& map, KeyFrameId current, const Atlas& atlas, int old, KeyFrameId candidate,
                           int current_index, const std::vector<double>& map_reach_m, const Pose& T_current_old,
                           double* moved_m, double* turned_deg) const;
  // The drift bound (LoopOptions::max_drift_ratio and friends) for the keyframes from the
  // candidate to the current one.
  bool LooksLikeDrift(const Map& map, KeyFrameId candidate, KeyFrameId current, const Pose& T_cur_w_new,
                      double* moved_m, double* turned_deg) const;
  // Moves the current keyframe's neighbourhood onto the loop, fuses the points across it, then
  // solves the pose graph and moves the map by it; false when the solve failed.
  bool Correct(KeyFrameId kf, KeyFrameId candidate, const Pose& T_cand_cur, Map& map, std::mutex& mutex,
               const std::function<void(const LoopCorrection&)>& on_corrected, double* pose_graph_ms);
  // Keyframes by their correction, points by their reference keyframe's, and walls (when
  // given) by that of the first keyframe that saw them.
  void ApplyCorrection(const LoopCorrection& correction, const LoopCorrection* walls, Map& map) const;
  int FuseAcrossLoop(KeyFrameId kf, KeyFrameId candidate, Map& map) const;
  // The two-stage check (LoopOptions::min_hypothesis_inliers and friends) of `candidate` (of
  // `candidate_map`) against keyframe `current` of `map`, from their descriptor pairs; the
  // maps are locked only to collect the guided pairs.
  GeometricCheckResult Verify(const std::vector<PointPair>& pairs, int min_hypothesis_inliers, KeyFrameId candidate,
                              const Map& candidate_map, KeyFrameId current, const Map& map, std::mutex& mutex) const;
  // The first of `verifications` (in rank order) that Verify accepts, each candidate in the map
  // `map_of` names; nullopt when none does.
  std::optional<Verified> FirstVerified(const std::vector<Verification>& verifications, int min_hypothesis_inliers,
                                        const std::function<const Map&(const PlaceCandidate&)>& map_of,
                                        KeyFrameId current, const Map& map, std::mutex& mutex) const;

  LoopOptions options_;
  PinholeIntrinsics intrinsics_;
  ScalePyramid pyramid_;
  int solver_threads_;
  KeyFrameDatabase places_;
  std::vector<Group> groups_;    // of the last keyframe looked up
  KeyFrameDatabase old_places_;  // the atlas's keyframes, tagged with their map's index
  std::vector<Group> merge_groups_;
  LoopReport report_;
  double query_ms_sum_ = 0.0, pose_graph_ms_sum_ = 0.0, correction_ms_sum_ = 0.0;
};

}  // namespace bimslam::slam
