// Wall-matching scores (the paper's Sec. IV-B): for every wall the SLAM detected, whether the
// BIM wall it was matched to is the one it really is.
//
//   precision          = correct / matched: the share of matched detected walls whose predicted
//                        BIM wall and face are the ground truth's ("the percentage of detected
//                        walls whose predicted BIM match agrees with the ground-truth match");
//   precision_coplanar = the same, counting a predicted BIM face that lies in the true face's
//                        plane as correct: the paper finds most mismatches "between coplanar walls
//                        from adjacent rooms", which give the back-end identical constraints
//                        because it uses only the plane (n, d) of each wall. Here the true plane
//                        is that of the coplanar faces holding most of the detection's pixels
//                        together, so that a map wall merged across a door into two collinear
//                        planned walls (its pixels split between them, neither with half) has one;
//   match_rate         = matched / detected: the paper's MR, the share of detected walls that
//                        were matched at all (it falls when deviated BIM walls are rejected).
//
// A matched detection with no ground-truth wall (e.g. a wall-like board stack) counts as matched
// and not correct. Wall indices are indices into the as-planned model the scene was built from
// (scenes::Scene::plan, the pixel labels' wall_index), not into the perturbed prior: map a
// prior's wall to the plan with bim::Model::WallIndex(id).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "bimslam/bim/model.h"

namespace bimslam::bench {

struct WallMatchRecord {
  std::string detected_id;               // the SLAM's id of the detected (map) wall
  std::optional<size_t> truth_wall;      // from the pixel labels; nullopt: not a BIM wall
  int truth_face = 0;                    // +1 / -1; 0 when unknown (any face is right)
  std::optional<size_t> predicted_wall;  // nullopt: not matched
  int predicted_face = 0;                // +1 / -1 for the BIM face it was matched to
  // The face of the true plane (WallLabelVotes::CoplanarMajority), for precision_coplanar;
  // nullopt: not on a BIM wall's plane. Unset, the truth above stands for it.
  std::optional<size_t> plane_wall;
  int plane_face = 0;
};

struct WallMatchOutcome {
  WallMatchRecord record;
  bool matched = false;
  bool correct = false;           // same wall, and same face when both are known
  bool correct_coplanar = false;  // correct, or the predicted face is coplanar with the true one
};

// Two faces are coplanar when their normals agree within angle_rad (same orientation: the two
// faces of one wall never are) and each face's centroid is within distance_m of the other's
// plane. The defaults are tight next to the matcher's own gates (tau_p = 0.77): coplanar walls
// of a plan share a line, and only construction tolerance (about 1 cm, 0.3 deg) separates them.
struct CoplanarTolerance {
  double angle_rad = 1.0 * 3.14159265358979323846 / 180.0;
  double distance_m = 0.05;
  std::vector<std::string> Validate() const;
};

struct WallMatchingResult {
  size_t detected = 0, matched = 0, correct = 0, correct_coplanar = 0;
  // Of the matched detections without a strict truth (none of its faces holds half the pixels),
  // which strict precision counts wrong whatever they were matched to: those on a BIM plane
  // (pixels spread over faces of one plane, e.g. a map wall along a line of planned walls) and
  // those on no BIM wall (furniture, a board stack).
  size_t matched_spread = 0, matched_not_a_wall = 0;
  std::optional<double> precision, precision_coplanar;  // nullopt when nothing was matched
  std::optional<double> match_rate;                     // nullopt when nothing was detected
  std::vector<WallMatchOutcome> walls;                  // one per record, in order
};

bool FacesCoplanar(const bim::Wall& a, int face_a, const bim::Wall& b, int face_b,
                   const CoplanarTolerance& tolerance = {});

// Wall indices in the records must index plan.walls (asserted).
WallMatchingResult ScoreWallMatching(const std::vector<WallMatchRecord>& records, const bim::Model& plan,
                                     const CoplanarTolerance& tolerance = {});

// The ground-truth wall of one detected wall from its pixels' labels: add each wall pixel's
// (wall_index, wall_face), then take the majority. Pixels labelled -1 (not a BIM wall) vote too,
// so that a detection mostly on clutter has no ground-truth wall.
class WallLabelVotes {
 public:
  void Add(std::int32_t wall_index, int face, size_t count = 1);
  size_t total() const { return total_; }
  // The (wall index, face) with the most votes when it has at least min_fraction of them, and
  // the wall is a BIM wall; nullopt otherwise.
  std::optional<std::pair<size_t, int>> Majority(double min_fraction = 0.5) const;
  // The face with the most votes among those whose coplanar faces (FacesCoplanar) hold, with
  // it, at least min_fraction of the votes: the plane a detection lies on when its pixels split
  // between collinear walls; nullopt when no such plane holds enough. Wall indices index plan.
  std::optional<std::pair<size_t, int>> CoplanarMajority(const bim::Model& plan, double min_fraction = 0.5,
                                                         const CoplanarTolerance& tolerance = {}) const;

 private:
  std::map<std::pair<std::int32_t, int>, size_t> votes_;
  size_t total_ = 0;
};

}  // namespace bimslam::bench
