// The BIM side of the mapper: waits for the initial alignment, validates it by the next walls,
// matches every stable map wall to a BIM face (moving a match along a surface the plan splits,
// revoking one the optimisation cannot fit), and hands the matches to the back-end.
// Used under the map's mutex.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include "bimslam/slam/bim_prior.h"
#include "bimslam/slam/map.h"

namespace bimslam::slam {

struct BimTimings {
  double align_ms = 0.0, match_ms = 0.0, relabel_ms = 0.0;
  int align_calls = 0, match_calls = 0, relabel_calls = 0;
};

class BimState {
 public:
  // same_surface_m: how far apart the map itself keeps two overlapping walls it regards as one
  // surface (WallsOptions::associate_distance_m).
  BimState(const BimOptions& options, const bim::Model& prior,
           double same_surface_m = WallsOptions{}.associate_distance_m);

  // After a keyframe's walls are in the map. True when walls are newly held by the BIM: new
  // matches under a confirmed alignment, or its confirmation (its matches pull from then on).
  // A match moved along its plane or a floor newly held is not reported.
  bool Update(const Map& map);
  // The matched walls' faces in the map frame, with the factor's sqrt information.
  std::map<WallId, std::pair<Plane, double>> Targets() const;
  // After an optimisation with the BIM's factors (the local bundle adjustment or the structural
  // optimisation; the map's walls as it left them): a match
  // whose wall is still more than options().revoke_angle_deg off its face at revoke_after
  // optimisations in a row is revoked, its face freed, and the wall never offered that face
  // again. Returns how many were revoked.
  int CheckMatches(const Map& map);
  // The matches revoked so far, with the wall's angle to its face (degrees) that revoked them.
  const std::vector<std::pair<WallMatch, double>>& revoked() const { return revoked_; }
  // The targets of the walls in an optimisation problem.
  std::map<WallId, std::pair<Plane, double>> TargetsFor(const std::map<WallId, Plane>& walls) const {
    std::map<WallId, std::pair<Plane, double>> out;
    for (const auto& [wall, target] : Targets()) {
      if (walls.count(wall)) out.emplace(wall, target);
    }
    return out;
  }

  const BimOptions& options() const { return options_; }
  bool aligned() const { return aligned_; }
  bool validated() const { return validated_; }
  const AlignmentResult& alignment() const { return alignment_; }
  const std::vector<WallMatch>& matches() const { return matches_; }
  // The matches of the earlier maps' confirmed alignments, then the current map's if its
  // alignment is confirmed (those under a tentative one never pulled the map, and may be wrong).
  std::vector<WallMatch> AllMatches() const {
    std::vector<WallMatch> all = archived_matches_;
    if (aligned_ && validated_) all.insert(all.end(), matches_.begin(), matches_.end());
    return all;
  }
  const BimTimings& timings() const { return timings_; }
  int rejected_alignments() const { return static_cast<int>(rejected_.size()); }
  // Each rejected alignment in words: its map walls, residual and why.
  const std::vector<std::string>& rejections() const { return rejections_; }
  void Reset();  // everything starts again (the rejected pairs are kept)
  // A new map, in the old one's frame: a confirmed alignment is kept as a tentative one (see
  // BimOptions::carry_over); the matches start again.
  void NewMap();
  int carried_over() const { return carried_over_; }
  // Alignments found near the prior the earlier maps carried (BimOptions::align_near_prior).
  int aligned_near_prior() const { return aligned_near_prior_; }
  // Confirmed alignments refined by their walls (BimOptions::refine).
  int refined() const { return refined_; }
  // Matches moved to a face on the same plane that their walls cover more
  // (BimOptions::relabel_coplanar).
  int relabelled() const { return relabelled_; }
  // Matches given up by walls standing before the wall that took their face (a cabinet's front
  // matched before the wall behind it was).
  int yielded() const { return yielded_; }
  // What the earlier maps' last confirmed alignment says of this map's, when it says anything.
  const std::optional<AlignmentPrior>& prior() const { return prior_; }
  // Per map so far (the current one last), its alignment if confirmed when it ended (the
  // current map: now), nullopt if not.
  std::vector<std::optional<Pose>> MapAlignments() const {
    std::vector<std::optional<Pose>> all = ended_maps_;
    all.push_back(Confirmed());
    return all;
  }
  // The map's floor walls the BIM's floor level holds (BimOptions::floor).
  const std::vector<WallId>& floor_walls() const { return floor_walls_; }

 private:
  // The per-match vectors (matches_, match_face_, match_misfits_, match_weight_score_) kept in
  // step: all cleared, or the i'th dropped.
  void ClearMatches();
  void DropMatch(size_t i);
  bool Validate(const MapWall& wall);
  // Whether a wall lies on a plane, within the validation's gates: pieces of one physical wall.
  bool OnPlane(const MapWall& wall, const Plane& plane) const;
  // How a wall stands to the holder of a face (map frame): the holder's surface if on its plane
  // and, when the two were seen side by side and overlap along it, no further from it than the
  // map's own association distance. Beyond that, a surface the map kept apart before or behind
  // the other along the face's normal (a cabinet's front stands before a wall, never behind
  // it), however close to the plane the validation's gates allow. Off the plane: apart.
  enum class Standing { kSameSurface, kBehind, kBefore, kApart };
  Standing StandingTo(const MapWall& wall, const MapWall& holder, bool seen_beside, const Plane& face) const;
  // Whether a wall lies on none of the planes the validation has counted.
  bool OnNewPlane(const MapWall& wall) const;
  // The faces a wall may still be matched to: those no map wall holds, and those held only by
  // pieces of the same physical wall (StandingTo, or never seen beside it: see
  // BimOptions::share_unseen_holder). One planned surface is not matched to two distinct map
  // walls: a face on one plane with a face a distinct wall holds (walls in line) is taken too,
  // unless the holder stands before the wall (and yields the face once the wall takes it).
  // Per map wall, the walls seen from a keyframe that saw it (itself among them): surfaces
  // that exist side by side.
  using SeenTogether = std::map<WallId, std::set<WallId>>;
  SeenTogether SeenTogetherIn(const Map& map) const;
  // Whether wall b was seen from a keyframe that saw wall a.
  static bool SeenBeside(const SeenTogether& together, WallId a, WallId b);
  std::vector<bool> TakenFor(const MapWall& wall, const Map& map, const SeenTogether& together) const;
  // Before a wall takes a face: the matches of the walls standing before it on that face's plane,
  // seen beside it, are dropped (their walls find the face taken from then on); *first_new, the
  // index of this update's first new match, follows the erasures.
  void YieldTo(const MapWall& wall, int face, const Map& map, const SeenTogether& together, size_t* first_new);
  // Whether a wall's normal is within the validation angle of some planned face's (map frame).
  bool AlongPlannedDirection(const MapWall& wall) const;
  void Reject(const std::string& why);
  // Once confirmed: the alignment refined by all the walls on planned faces (RefineAlignment).
  void Refine(const std::vector<MapWall>& walls);
  // The inlier points of these walls' observations in the map's keyframes, at their poses now.
  static std::map<WallId, SeenPoints> SeenPointsOf(const Map& map, const std::set<WallId>& walls);
  // Each match from the first'th on moved to the face on its plane its wall was seen on most
  // (relabel_basis), when that is another: by the relabel margin for matches held so far, by
  // any amount for fresh ones (just made by the score, which knows no support).
  void Relabel(const Map& map, const SeenTogether& together, size_t first, bool fresh);
  // The map's floor walls on the planned floor level (within the validation's gates).
  void FindFloors(const Map& map);
  // The wall-to-BIM factor's sqrt information for a score s: 1 / sqrt(beta * s), s floored.
  double SqrtInformation(double score) const;

  std::optional<Pose> Confirmed() const {
    if (!(aligned_ && validated_)) return std::nullopt;
    return alignment_.T_map_bim;
  }

  BimOptions options_;
  double same_surface_m_;
  std::vector<BimFace> faces_;      // BIM frame
  std::vector<BimFace> faces_map_;  // map frame, once aligned
  double floor_z_ = 0.0;
  bool aligned_ = false;
  AlignmentResult alignment_;
  std::vector<std::pair<WallId, WallId>> rejected_;
  std::vector<std::string> rejections_;
  std::vector<WallMatch> matches_;
  std::vector<WallMatch> archived_matches_;      // of earlier maps, under confirmed alignments
  std::vector<std::optional<Pose>> ended_maps_;  // the earlier maps' confirmed alignments
  std::vector<int> match_face_;                  // face index per match
  std::vector<std::vector<int>> coplanar_;       // per face, the faces OnOnePlane with it (itself first)
  std::vector<int> match_misfits_;               // optimisations in a row that left the match an outlier
  // Per match, the score it was made with (the best over the faces then, its plane's among
  // them): its factor's weight. Moving it along its plane (Relabel) leaves the constraint as it
  // was: faces on one plane constrain a wall alike.
  std::vector<double> match_weight_score_;
  std::vector<std::pair<WallId, int>> revoked_faces_;  // (wall, face index): never offered again
  std::vector<std::pair<WallMatch, double>> revoked_;
  Plane floor_map_{Eigen::Vector3d::UnitZ(), 0.0};  // the BIM's floor level, map frame, once aligned
  std::vector<WallId> floor_walls_;
  int checked_ = 0, failed_ = 0;
  // The planes the validation has counted (the aligned pair's first): map walls on one plane
  // (pieces of one long wall not merged yet) are one piece of evidence, not several.
  std::vector<Plane> checked_planes_;
  bool validated_ = false;
  int carried_over_ = 0;
  // The last confirmed alignment, carried to this map across the gaps and the maps between,
  // with its reach; reset by a gap without a gyro.
  std::optional<AlignmentPrior> prior_;
  bool gap_pending_ = false;  // this map's gap is not in the prior's reach yet
  double map_path_m_ = 0.0;   // walked in this map so far (between its keyframes)
  int aligned_near_prior_ = 0;
  int refined_ = 0;
  int relabelled_ = 0;
  int yielded_ = 0;
  // The tentative alignment is one carried over to this map: a map turned against it turns
  // every wall away from the planned directions, so all stable walls are evidence.
  bool carried_ = false;
  // The tentative alignment is a later map's, on the named pair without a prior
  // (BimOptions::unambiguous_later_maps).
  bool named_later_ = false;
  BimTimings timings_;
};

}  // namespace bimslam::slam
