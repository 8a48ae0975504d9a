// The BIM in the loop (ivS-Graphs, paper Sec. III-C and III-D): the as-planned wall faces as
// fixed landmarks, the initial alignment of the map to the BIM from two named perpendicular
// walls, the continuous matching of map walls to BIM faces, and what the back-end needs to
// pull matched walls onto their faces.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "bimslam/bim/model.h"
#include "bimslam/core/plane.h"
#include "bimslam/core/pose.h"
#include "bimslam/slam/walls.h"

namespace bimslam::slam {

// The lateral term of the matching score: the centroid distance (the paper) or the gap between
// the seen segment and the face along the wall (0 where they overlap).
enum class LateralTerm { kCentroid, kOverlap };
template <>
struct EnumNames<LateralTerm> {
  static constexpr std::array<std::pair<LateralTerm, const char*>, 2> kValues{
      {{LateralTerm::kCentroid, "centroid"}, {LateralTerm::kOverlap, "overlap"}}};
};
// BimOptions::taken_best.
enum class TakenBest { kWait, kNext };
template <>
struct EnumNames<TakenBest> {
  static constexpr std::array<std::pair<TakenBest, const char*>, 2> kValues{
      {{TakenBest::kWait, "wait"}, {TakenBest::kNext, "next"}}};
};
// BimOptions::relabel_basis.
enum class RelabelBasis { kSupport, kLength };
template <>
struct EnumNames<RelabelBasis> {
  static constexpr std::array<std::pair<RelabelBasis, const char*>, 2> kValues{
      {{RelabelBasis::kSupport, "support"}, {RelabelBasis::kLength, "length"}}};
};

struct BimOptions {
  // The mode's and the user's word, not option keys (left out of VisitFields).
  bool enabled = false;
  std::vector<std::string> init_walls;  // the two perpendicular BIM walls named by the user
  double tau_perpendicular = 0.17;      // rad: |angle - 90 deg| of the map wall pair
  double tau_init = 0.30;               // m: largest alignment residual accepted
  double tau_p = 0.77;                  // plane-difference gate of matching
  double tau_c = 6.0;                   // m: lateral gate of matching
  double alpha = 0.70;                  // weight of the plane difference in the score
  double beta = 1e-2;                   // covariance scale of the wall-to-BIM factor
  double score_floor = 0.05;            // s is floored here in the covariance beta * s
  double huber_width = 1.0;             // on the whitened wall-to-BIM residual
  LateralTerm lateral = LateralTerm::kCentroid;
  // When the face a map wall scores best on is already held by a distinct map wall: "wait" leaves
  // the wall unmatched (to be tried again at later keyframes), as such a wall is most often the
  // holder's own surface seen again after drift and not merged yet, which the next face's factor
  // would pull onto a wall it is not; "next" takes the best free face instead.
  TakenBest taken_best = TakenBest::kWait;
  int min_observations = 3;   // a map wall is stable when seen this often...
  double min_length_m = 0.8;  // ...and this long
  // Beyond the paper: after an alignment, this many new stable walls are checked against the
  // BIM; if three quarters of them find no face within validation_angle / validation_offset, it
  // is rejected (an omitted wall has no face either, hence not at the first miss). Walls on one
  // plane within those gates (pieces of one wall, or of the aligned pair) count once; walls
  // turned away from every planned face (beyond validation_angle) are not counted.
  int validation_walls = 4;
  // Beyond that: an alignment of a later map on the named pair without a prior (the named walls
  // need not be in view there) is confirmed only once its walls support it better than every
  // look-alike placement of the same two map walls (LookAlikeSupport); until then the next
  // walls go on being counted, and it is rejected if still tied at three times
  // validation_walls. The first map's named pair is the user's word and is not questioned.
  bool unambiguous_later_maps = true;
  double validation_angle_deg = 6.0;
  double validation_offset_m = 0.35;
  // When tracking is lost for long and a new map starts where the camera was carried to (by the
  // gyro), the new map is in the old one's frame: a confirmed alignment is carried over to it,
  // tentatively, to be confirmed again by the new map's next walls as above before it pulls the
  // map. Off: every new map waits for a named pair again.
  bool carry_over = true;
  // Beyond the paper: a new map whose predecessors had a confirmed alignment is aligned near
  // the one they carry across the gaps (AlignNearPrior), from any perpendicular pair of planned
  // faces within reach of it, not from the named pair: in a repetitive layout the named pair's
  // look-alike in the next module fits as well, and only where the camera came from tells them
  // apart. The reach is the tracker's propagation bound over each gap (KeyFrame::
  // start_reach_m of a map's first keyframe) plus prior_drift of the path walked in maps
  // never confirmed (visual odometry's drift, a few per cent of the distance). Off: such a map
  // waits for the named pair.
  bool align_near_prior = true;
  double prior_drift = 0.05;
  // Beyond the paper: a confirmed alignment is refined by every wall then on a planned face
  // (RefineAlignment), not left as good as the pair it came from. Off by default: at full
  // length it placed cs1 in the plan's frame 21 % better but left the ATE 4 % worse, and moved
  // office1-1's later maps by changing what they inherit (bench/RESULTS.md).
  bool refine = false;
  // Beyond the paper: a match's plane is fixed, but the plan often splits one surface into walls
  // in line (a corridor wall at each partition), and a wall first seen over a stretch of one may
  // turn out to lie mostly on its neighbour. The match then moves to the face on the same plane
  // the wall was seen on most: the factor pulls onto the same plane, and the deviation report
  // names the BIM wall that was built there. relabel_basis says what "most" is:
  //   support: the wall's observed inlier points, at their keyframes' current poses, that lie
  //     within the face's stretch, each weighted by the inliers it stands for (SupportOn), by
  //     more than relabel_margin_share of them all. A wall seen along a whole line of faces is
  //     given the one it was looked at most, and the points move with the optimised poses.
  //   length: the seen segment's covered length (CoveredLength), by more than relabel_margin_m.
  //     A wall covering two faces whole goes to the longer one.
  bool relabel_coplanar = true;
  RelabelBasis relabel_basis = RelabelBasis::kSupport;
  double relabel_margin_share = 0.1;
  double relabel_margin_m = 0.1;
  // Beyond the paper: a wall whose face a distinct map wall holds may still share it when the
  // two were never seen from one keyframe. Surfaces that exist side by side (a board stack in
  // front of a wall) are seen together; a wall seen again after the pose jumped (a reanchor by
  // the gyro across a loss) is seen apart from its first map wall, and its factor pulls the jump
  // back. Off: such a wall waits, as taken_best says.
  bool share_unseen_holder = true;
  // Beyond the paper: a match is fixed, but not against the evidence. After each optimisation
  // with the BIM's factors (the local bundle adjustment and the structural optimisation alike),
  // a match whose wall its factor could not turn onto the face (still more than
  // revoke_angle_deg off it) at revoke_after optimisations in a row is revoked: the map wall is
  // not that face (a plane fitted across a corner or clutter, or a neighbour's face taken while
  // drift was large). The default is twice the paper's moderate as-built deviation (5 deg): a
  // right match is off by its wall's deviation and the map's remaining error, a few degrees.
  // The factor's own covariance (beta * s) is a weight, not a measured one, so it is not the
  // test: right matches routinely sit several of its sigmas off. revoke_after 0 keeps every match.
  double revoke_angle_deg = 10.0;
  int revoke_after = 2;
  // Beyond the paper: the BIM's floor level holds the map's floor as the faces hold its walls
  // (a fixed plane, the same factor at the floored score's covariance), bounding the vertical
  // drift that vertical walls cannot see. Only a floor within the validation gates of the
  // planned level (not a slab step, a table or a stair landing), once the alignment is confirmed.
  bool floor = true;
  // Beyond the paper: the maps a long loss separated are related in the SLAM's frame only by
  // where the gyro carried the camera across each gap; those whose alignment was confirmed are
  // related by the BIM as well, which is the better relation. At Finish every map is placed in
  // the first map's frame through its alignment (a map never confirmed through the nearest
  // confirmed map's, as BimFrameOfMap): one trajectory and one map in one frame, as a place
  // recognition's map merge would give. Off: each map stays where its start put it.
  bool merge_maps = true;

  // The method as the paper gives it: its parameters (the defaults above) with every rule
  // beyond it switched off (validation, the later maps' look-alike test, carry-over,
  // AlignNearPrior, refinement, relabelling, sharing an unseen holder's face, revoking, the
  // floor, placing maps by their alignments): the baseline the ablation of those rules measures
  // them against.
  static BimOptions Paper();

  template <typename V>
  void VisitFields(V& v) {
    v("tau_perpendicular", tau_perpendicular);
    v("tau_init", tau_init);
    v("tau_p", tau_p);
    v("tau_c", tau_c);
    v("alpha", alpha);
    v("beta", beta);
    v("score_floor", score_floor);
    v("huber_width", huber_width);
    v("lateral", lateral);
    v("taken_best", taken_best);
    v("min_observations", min_observations);
    v("min_length_m", min_length_m);
    v("validation_walls", validation_walls);
    v("validation_angle_deg", validation_angle_deg);
    v("validation_offset_m", validation_offset_m);
    v("unambiguous_later_maps", unambiguous_later_maps);
    v("carry_over", carry_over);
    v("align_near_prior", align_near_prior);
    v("prior_drift", prior_drift);
    v("refine", refine);
    v("relabel_coplanar", relabel_coplanar);
    v("relabel_basis", relabel_basis);
    v("relabel_margin_share", relabel_margin_share);
    v("relabel_margin_m", relabel_margin_m);
    v("share_unseen_holder", share_unseen_holder);
    v("revoke_angle_deg", revoke_angle_deg);
    v("revoke_after", revoke_after);
    v("floor", floor);
    v("merge_maps", merge_maps);
  }
  std::vector<std::string> Validate() const;
};

// One face of a BIM wall, in the BIM frame.
struct BimFace {
  std::string wall_id;
  int side = 1;
  Plane plane{Eigen::Vector3d::UnitX(), 0.0};
  Eigen::Vector3d start = Eigen::Vector3d::Zero(), end = Eigen::Vector3d::UnitX();  // at the base
  double height = 3.0;
  // Spans along the face (from start) one can walk through: doors and floor-level openings.
  std::vector<std::pair<double, double>> passages;
  Eigen::Vector3d Centroid() const { return 0.5 * (start + end) + Eigen::Vector3d(0, 0, 0.5 * height); }
};

std::vector<BimFace> FacesOf(const bim::Model& model);
// A map wall ready for alignment and matching: not the floor, seen often and long enough.
bool IsStable(const MapWall& wall, const BimOptions& options);
// The BIM's floor level: the lowest wall base.
double FloorElevation(const bim::Model& model);

struct AlignmentResult {
  bool accepted = false;
  double residual = 0.0;  // m
  Pose T_map_bim;
  WallId wall_a = -1, wall_b = -1;  // the map walls paired with the named walls (or the faces near the prior)
  int side_a = 1, side_b = 1;       // and the faces they are
  std::string bim_a, bim_b;         // of those BIM walls
  std::string reason;               // why not accepted, in words
};

// Tries every map-wall pair perpendicular within tau_perpendicular against the named walls
// (both pairings, both faces each: the geometry decides), with yaw and horizontal translation
// from the two walls' planes and height from the floor (or the walls' bottoms), the map being
// gravity-aligned. The residual is the RMS of how far the seen wall segments reach beyond the
// planned ones. Pairs in `rejected` are skipped. Hypotheses that put a camera (keyframe centres,
// map frame) inside a planned wall or outside the building are impossible and dropped: this
// tells apart placements of a symmetric layout that the walls alone cannot.
AlignmentResult AlignToBim(const std::vector<MapWall>& map_walls, const std::vector<BimFace>& faces,
                           const BimOptions& options, double bim_floor_z,
                           const std::vector<std::pair<WallId, WallId>>& rejected = {},
                           const std::vector<Eigen::Vector3d>& cameras_map = {});

// Where an earlier map's confirmed alignment, carried across the gaps, puts this map, and how
// far (m) the map's first camera may be from where it puts it.
struct AlignmentPrior {
  Pose T_map_bim;
  double radius_m = 0.0;
};

// Beyond the paper: the alignment of a map that starts after a loss. Every pair of stable map
// walls perpendicular within tau_perpendicular is fitted (as AlignToBim) to every pair of planned
// faces within reach of them under the prior: turned less than tau_perpendicular from them and
// within radius_m (at least validation_offset_m) plus validation_offset_m. A fit that moves the
// map's first camera (cameras_map.front(), else the map origin) more than the radius from where
// the prior puts it, with a residual above tau_init, or with cameras in walls is dropped. Of
// the rest, the one that puts the most other stable walls on planned faces (SupportsAlignment)
// wins, then the one that moves the camera least. The radius is the propagation's worst case;
// its error is most often far smaller, so the nearest placement is the likeliest of those the
// walls fit alike (a residual within tau_init tells them apart no better than the walls' noise).
AlignmentResult AlignNearPrior(const std::vector<MapWall>& map_walls, const std::vector<BimFace>& faces,
                               const BimOptions& options, double bim_floor_z, const AlignmentPrior& prior,
                               const std::vector<std::pair<WallId, WallId>>& rejected = {},
                               const std::vector<Eigen::Vector3d>& cameras_map = {});

// Beyond the paper: an alignment from two walls is as good as those two walls (a few
// centimetres, a degree); once more walls confirm it they all refine it. Each stable wall is
// paired with the planned face it lies on under the alignment (SupportsAlignment; the nearest
// plane when several), and yaw and horizontal translation are corrected by Gauss-Newton on the
// walls' centres' distances to their faces' planes and the walls' turns from them (a turn
// weighted by the wall's length / sqrt(12), the lever that relates a fitted plane's angle
// error to its offset error). Height, roll and pitch stay (gravity and the floor gave them).
// The pairing is made again after each step. nullopt when the pairs do not fix the horizontal
// translation (fewer than two walls on faces, or all faces parallel) or the correction would move the walls' placement (at
// their mean centre) by more than validation_offset_m (not a refinement: another alignment).
std::optional<Pose> RefineAlignment(const std::vector<MapWall>& map_walls, const std::vector<BimFace>& faces,
                                    const Pose& T_map_bim, const BimOptions& options);

// Whether a map wall lies on a planned face (map frame) within the validation's gates: turned
// less than validation_angle_deg from it, its centre within validation_offset_m of its plane,
// and reaching no more than validation_offset_m + 0.5 m beyond its ends (a wall seen through a
// door continues past the planned segment's end by the reveal).
bool SupportsAlignment(const MapWall& wall, const BimFace& face_map, const BimOptions& options);
// The first two of those: the wall on the plane (pieces of one physical wall lie on one).
bool LiesOnPlane(const MapWall& wall, const Plane& plane, const BimOptions& options);

// How many stable map walls a placement puts on planned faces (SupportsAlignment).
int PlacementSupport(const std::vector<MapWall>& map_walls, const std::vector<BimFace>& faces, const Pose& T_map_bim,
                     const BimOptions& options);
// Beyond the paper: the placements of an alignment's two map walls on any other pair of planned
// faces (look-alikes of the named pair in a repetitive or symmetric layout: the next office, the
// building turned half round) that fit within tau_init, are possible (CamerasInWalls) and move
// the map's cameras by more than validation_offset_m: the most walls one of them supports
// (PlacementSupport), or -1 when there is none.
int LookAlikeSupport(const std::vector<MapWall>& map_walls, const std::vector<BimFace>& faces,
                     const AlignmentResult& alignment, const BimOptions& options, double bim_floor_z,
                     const std::vector<Eigen::Vector3d>& cameras_map);

// Cameras (map frame, placed in the BIM by T_bim_map) inside a planned wall's slab (outside its
// passages) or more than `margin` outside the building's footprint.
int CamerasInWalls(const std::vector<BimFace>& faces, const std::vector<Eigen::Vector3d>& cameras_map,
                   const Pose& T_bim_map, double margin = 0.5);

struct WallMatch {
  WallId wall = -1;
  std::string bim_wall;
  int side = 1;
  double d_plane = 0.0, d_lat = 0.0, score = 0.0;
};

// The score of a map wall on a face (map frame), gates not applied.
WallMatch ScoreMatch(const MapWall& wall, const BimFace& face_map, const BimOptions& options);
// The best BIM face for a map wall (faces already in the map frame), or nullopt when none is
// within the gates; faces in `taken` (indices) are not offered.
std::optional<WallMatch> MatchWall(const MapWall& wall, const std::vector<BimFace>& faces_map,
                                   const std::vector<bool>& taken, const BimOptions& options, int* face_index);

// The lateral distances of the score: between centroids across the wall's normal (the paper),
// or the gap along the wall between the seen and the planned segments (0 when inside).
double LateralCentroidDistance(const MapWall& wall, const BimFace& face);
double LateralOverlapGap(const MapWall& wall, const BimFace& face);
// How far two map walls' seen segments overlap along the first one's direction (negative: the
// gap between them).
double AlongOverlap(const MapWall& a, const MapWall& b);
// The length of the map wall's segment that lies along the face's stretch (m, >= 0).
double CoveredLength(const MapWall& wall, const BimFace& face);
// Where along its plane a map wall was seen: points in the map frame, each with the weight
// (inlier pixels) it stands for.
struct SeenPoints {
  std::vector<Eigen::Vector3d> points;
  std::vector<double> weights;
  double total = 0.0;
  void Add(const Eigen::Vector3d& p, double weight);
};
// The weight of the points that lie within the face's stretch along it (their height and
// distance from the face do not count).
double SupportOn(const SeenPoints& seen, const BimFace& face);
// Two faces on one plane, facing one way (within a centimetre and half a degree): the same
// constraint on a map wall.
bool OnOnePlane(const BimFace& a, const BimFace& b);

BimFace Transformed(const BimFace& face, const Pose& T_map_bim);

}  // namespace bimslam::slam
