// Walls as landmarks (the vS-Graphs analog): which pixels are wall (a segmenter), the wall and
// floor planes they lie on (RANSAC detection with a covariance and the segment's extent), and
// the walls of the map they are associated with.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bimslam/core/camera_model.h"
#include "bimslam/core/plane.h"
#include "bimslam/core/pose.h"
#include "bimslam/core/random.h"
#include "bimslam/core/rgbd_frame.h"
#include "bimslam/slam/option_fields.h"

namespace bimslam::slam {

// ---- segmentation --------------------------------------------------------------------------

enum class RegionKind : std::uint8_t { kWall, kFloor };

struct Segmentation {
  Image<std::int32_t> region;     // per pixel: region index, -1 for none
  std::vector<RegionKind> kinds;  // per region
};

// The oracle: groups the ground-truth labels by wall instance and face ids (no network can
// know them), with the errors such a network makes on top. An upper bound on segmentation, for
// comparison only, never a default. Rates are per wall region and frame.
struct OracleSegmenterOptions {
  double miss_probability = 0.05;           // a whole wall region not found
  double hole_probability = 0.25;           // a blob of the region missed
  int border_pixels = 2;                    // borders eroded or dilated by up to this many pixels
  double bleed_probability = 0.15;          // the wall label bleeding onto adjacent clutter
  double false_positive_probability = 0.3;  // wall-like planar clutter (cabinets, board stacks) called wall
  template <typename V>
  void VisitFields(V& v) {
    v("miss_probability", miss_probability);
    v("hole_probability", hole_probability);
    v("border_pixels", border_pixels);
    v("bleed_probability", bleed_probability);
    v("false_positive_probability", false_positive_probability);
  }
  std::vector<std::string> Validate() const;
};

// A segmentation network's wall and floor output, modelled from the frame's semantic class per
// pixel alone (wall, floor, clutter; never the instance or face ids, which no network sees), as
// a panoptic network errs:
// - whole wall segments (connected pieces of the true wall mask) missed, the more so the smaller
//   and the more cluttered: P(miss) = 1 - (1 - miss_probability) (1 - exp(-a / small_wall_share))
//   (1 - clutter_miss_probability c), with a the segment's share of the image and c the clutter
//   share of its bounding box (clutter pixels there over those and the segment's own);
// - wall-like furniture and board stacks called wall, a connected piece at a time;
// - the wall mask's boundary eroded or dilated by a shift drawn per frame in
//   [-border_pixels, border_pixels];
// - instances as the connected pieces of the resulting mask: walls meeting at a corner and
//   coplanar neighbours are one instance, a wall behind an occluder is two;
// - every draw from the frame's own generator (seed, t_ns): errors flicker from frame to frame
//   but do not depend on which frames came before; region indices are shuffled per frame, so
//   they carry no identity across frames.
// The floor class is one floor region where no wall is.
//
// Calibration: EMSANet (Seichter et al., "Efficient Multi-Task RGB-D Scene Analysis for Indoor
// Environments", IJCNN 2022, arXiv:2207.04526), a panoptic RGB-D network for indoor scenes,
// scores a wall IoU of 0.827 on the ScanNet benchmark's 2D semantic label task (hidden test set,
// its entry in the benchmark's per-class table, kaldir.vc.in.tum.de/scannet_benchmark/
// semantic_label_2d; floor 0.922, class mean 0.600). On frames like
// the benchmark's, furnished rooms (office1 and office2 finished, cs3-furn; the D435i at
// 424x240), the defaults give a wall-pixel IoU of 0.82 (0.84 / 0.82 / 0.81; 14 % of the wall
// pixels missed, mostly by whole-segment misses, and 5 % of those called wall not wall), test
// NetworkSegmenter.DefaultsGiveThePublishedWallIouOnFurnishedRooms. On the default scenario's
// early construction site, with large clear walls and little furniture, they give 0.92.
struct NetworkSegmenterOptions {
  int border_pixels = 2;                     // at the frame's resolution
  double miss_probability = 0.06;            // a large, unoccluded wall segment missed in a frame
  double small_wall_share = 0.02;            // image share at which size alone misses a segment with P = 1/e (0: off)
  double clutter_miss_probability = 0.5;     // added P(miss) of a segment whose bounding box were all clutter
  double false_positive_probability = 0.18;  // a piece of wall-like furniture or a board stack called wall
  template <typename V>
  void VisitFields(V& v) {
    v("border_pixels", border_pixels);
    v("miss_probability", miss_probability);
    v("small_wall_share", small_wall_share);
    v("clutter_miss_probability", clutter_miss_probability);
    v("false_positive_probability", false_positive_probability);
  }
  std::vector<std::string> Validate() const;
};

// The network model's miss probability of a wall segment covering image_share of the image with
// clutter_share of its bounding box cluttered (the law above).
double NetworkMissProbability(const NetworkSegmenterOptions& options, double image_share, double clutter_share);

// Large planar regions from depth alone, for any recording (no labels): planes fitted in inverse
// depth (a stereo camera's noise is k on 1/z at every depth) on a grid of cells, grown over the
// cells and then the border pixels that fit the region's plane within the noise; large regions
// are kept, vertical ones as walls, those facing up as floor (given up in the camera frame).
struct GeometricSegmenterOptions {
  int cell_pixels = 8;
  double noise_at_1m = kDepthNoiseAt1m;  // sigma of 1/z (1/m): sigma_z = noise_at_1m z^2
  double max_depth_m = 6.0;              // pixels beyond are not used
  double min_valid_fraction = 0.6;       // of a cell's pixels with depth, for it to be fitted
  double planar_sigmas = 2.0;            // a cell is planar when its fit's RMS residual is this many sigma
  double merge_sigmas =
      2.0;  // a planar cell joins a region when its pixels' RMS residual to the region's plane is this
  double pixel_sigmas = 3.0;             // a border pixel joins a neighbouring region within this
  int min_region_pixels = 600;           // the smallest region kept (the detector's min_points x sample_stride^2)
  double vertical_tolerance_deg = 12.0;  // wall normals this close to horizontal
  double floor_tolerance_deg = 12.0;     // floor normals this close to up
  // A wall rises to the ceiling, above the desks, cabinets and stacks that stand before walls: a
  // vertical region whose top the image shows (the image's top edge does not cut it) is a wall
  // only when it reaches this high relative to the camera (up positive; -inf: no test). Rooms
  // are at least 2.5 m high (workplace rules, e.g. Germany's ASR A1.2 for rooms up to 50 m2)
  // and a handheld camera is at 1.2-1.7 m, so a wall's top is at least 0.8 m above it; desks
  // are at 0.75 m, cabinets, shelves and panel stacks at 1.0-2.0 m. A masonry wall still being
  // laid, its top below that, is not taken until it is.
  double min_top_above_camera_m = 0.8;
  // The floor lies as far below the camera as the camera is carried (1.2-1.7 m, as above); the
  // tops of desks (0.72-0.76 m high), tables and counters (up to 0.9 m) lie less than 1.0 m below
  // it. A region facing up is the floor only when its plane is at least this far below the
  // camera: nearer, it is furniture, and taken for the floor it would pull the map's height by
  // the furniture's. 0 (the default): no test, until its ablation over the suite is positive
  // (docs/decisions/0013-the-floor-is-below-the-desks.md); 1.1 m is the value derived above.
  double min_floor_below_camera_m = 0.0;
  // Nor is a vertical region a wall when, along most of its top edges (more than this share of
  // the edge pixels that have depth above them, when they are at least a cell wide), a surface
  // farther away shows just above it (edge_gap_pixels up, farther by 3 sigma_z and at least
  // behind_min_m): the wall behind an object that stands before it (1: no test).
  double max_behind_share = 0.5;
  int edge_gap_pixels = 2;
  double behind_min_m = 0.1;
  // Nor when a wall shows around it: above or below it, or both left and right of it. On a
  // side, along most of the rows (columns) that reach another region within two cells beyond
  // the edge, the first such region is a vertical plane parallel to it (within
  // vertical_tolerance_deg), behind it by at least before_wall_sigmas sigma_z and
  // before_wall_min_m and at most max_before_wall_m, the two fitted planes compared at the edge.
  // That is an object standing before a wall: a cabinet whose top the view cuts, one below the
  // eye whose top surface hides the wall just above its edge from the test above, a notice
  // board or a radiator on a wall. A plane fitted over a region's hundreds of pixels is known
  // far better than one pixel's sigma_z, so one sigma_z tells a board 12 mm proud of its wall.
  // A wall's neighbours are the ceiling, the floor and the walls it meets, which come towards
  // the camera, or the far side of an opening, metres away (max_before_wall_m 0: no test).
  double max_before_wall_m = 1.0;
  double before_wall_sigmas = 1.0;
  double before_wall_min_m = 0.005;
  template <typename V>
  void VisitFields(V& v) {
    v("cell_pixels", cell_pixels);
    v("noise_at_1m", noise_at_1m);
    v("max_depth_m", max_depth_m);
    v("min_valid_fraction", min_valid_fraction);
    v("planar_sigmas", planar_sigmas);
    v("merge_sigmas", merge_sigmas);
    v("pixel_sigmas", pixel_sigmas);
    v("min_region_pixels", min_region_pixels);
    v("min_top_above_camera_m", min_top_above_camera_m);
    v("min_floor_below_camera_m", min_floor_below_camera_m);
    v("max_behind_share", max_behind_share);
    v("edge_gap_pixels", edge_gap_pixels);
    v("behind_min_m", behind_min_m);
    v("max_before_wall_m", max_before_wall_m);
    v("before_wall_sigmas", before_wall_sigmas);
    v("before_wall_min_m", before_wall_min_m);
    v("vertical_tolerance_deg", vertical_tolerance_deg);
    v("floor_tolerance_deg", floor_tolerance_deg);
  }
  std::vector<std::string> Validate() const;
};

class Segmenter {
 public:
  virtual ~Segmenter() = default;
  // up_c: the world's up in the camera frame (gravity or the floor), when known.
  virtual Segmentation Segment(const RgbdFrame& frame, const CameraModel& camera,
                               const std::optional<Eigen::Vector3d>& up_c) = 0;
};

// Need frames with labels (the network model reads only their semantic classes).
std::unique_ptr<Segmenter> MakeOracleSegmenter(const OracleSegmenterOptions& options, std::uint64_t seed);
std::unique_ptr<Segmenter> MakeNetworkSegmenter(const NetworkSegmenterOptions& options, std::uint64_t seed);
std::unique_ptr<Segmenter> MakeGeometricSegmenter(const GeometricSegmenterOptions& options);

// ---- detection -----------------------------------------------------------------------------

struct WallDetectorOptions {
  int sample_stride = 2;  // every n-th pixel in u and v
  int ransac_iterations = 60;
  // Depth noise sigma_z = noise_at_1m * z^2 (structured light and stereo both grow with z^2): the
  // sensor's, for the fit's weights and covariance. Along a plane's normal a depth error counts
  // |n . ray| of itself, so a slanted wall's points are weighted by that too.
  double noise_at_1m = kDepthNoiseAt1m;
  // The RANSAC inlier band: inlier_band_sigmas sigma_z at the sample's depth, at least
  // min_inlier_band_m. Narrower than the noise's 3 sigma on purpose: RANSAC then seeks the
  // densest plane, and at range, where 3 sigma_z is half a metre, a wider band takes in the desks
  // and cabinets standing before a far wall, and the plane through both wins.
  double inlier_band_sigmas = 1.2;
  double min_inlier_band_m = 0.01;
  double min_inlier_fraction = 0.6;
  int min_points = 150;
  double min_length_m = 0.4;
  double min_height_m = 0.4;
  double max_tilt_deg = 8.0;  // walls: normal this close to horizontal
  double max_depth_m = 6.0;
  // Walls whose fitted normal has a larger standard deviation (azimuth or elevation, from the
  // fit's covariance) are dropped: three of them span the map's association angle.
  double max_normal_sigma_deg = 2.5;
  // Planes fitted per region, each by RANSAC on the points the earlier ones left and each held
  // to the checks above: a segmenter whose regions are connected pieces of a wall mask gives one
  // region for two walls meeting at a corner. The region must be planar as a whole: its planes
  // together explain min_inlier_fraction of its points. A further plane must hold this share of
  // the region's points: what the planes before it leave is mostly no wall (the noise tails
  // beyond their 3-sigma bands, clutter the mask took in, scaffold poles in a row), and planes
  // fitted to it are short and turned.
  int max_planes_per_region = 1;
  double further_plane_min_share = 0.2;
  template <typename V>
  void VisitFields(V& v) {
    v("sample_stride", sample_stride);
    v("ransac_iterations", ransac_iterations);
    v("noise_at_1m", noise_at_1m);
    v("inlier_band_sigmas", inlier_band_sigmas);
    v("min_inlier_band_m", min_inlier_band_m);
    v("min_inlier_fraction", min_inlier_fraction);
    v("min_points", min_points);
    v("min_length_m", min_length_m);
    v("min_height_m", min_height_m);
    v("max_tilt_deg", max_tilt_deg);
    v("max_depth_m", max_depth_m);
    v("max_normal_sigma_deg", max_normal_sigma_deg);
    v("max_planes_per_region", max_planes_per_region);
    v("further_plane_min_share", further_plane_min_share);
  }
  std::vector<std::string> Validate() const;
};

// One detected plane in the camera frame: a wall face (normal towards the camera) or the floor.
struct PlaneObservation {
  Plane plane_c{Eigen::Vector3d::UnitX(), 0.0};
  // Covariance of the plane's minimal form (azimuth, elevation, distance) as fitted, expressed
  // in the frame R_fit_c * camera, where R_fit_c keeps the normal away from the form's poles.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d R_fit_c = Eigen::Matrix3d::Identity();
  Eigen::Vector3d centroid_c = Eigen::Vector3d::Zero();
  // Inlier points in the camera frame (subsampled), for the extent once the pose is known.
  std::vector<Eigen::Vector3d> points_c;
  int inliers = 0;
  bool floor = false;
  // Ground-truth label votes of the inlier pixels (from the frame's labels when it has them;
  // for evaluation only, never for estimation): key wall_index * 2 + (face > 0) for a pixel on
  // a wall face, -2 - its semantic class for one on no face (furniture, a wall's top or reveal,
  // studs), and the count.
  std::map<std::int64_t, int> votes;
};

// RANSAC per region (seeded; up to max_planes_per_region planes), weighted least-squares
// refit, covariance, checks; walls oriented towards the camera. Holds the camera's ray table.
class PlaneDetector {
 public:
  PlaneDetector(const CameraModel& camera, const WallDetectorOptions& options);
  std::vector<PlaneObservation> Detect(const RgbdFrame& frame, const Segmentation& segmentation,
                                       const std::optional<Eigen::Vector3d>& up_c, Rng& rng) const;

 private:
  CameraModel camera_;
  WallDetectorOptions options_;
  std::vector<Eigen::Vector3f> rays_;  // per pixel, z = 1
};

// ---- map walls -------------------------------------------------------------------------------

using WallId = std::int64_t;

struct MapWall {
  WallId id = -1;
  Plane plane_w{Eigen::Vector3d::UnitX(), 0.0};
  bool floor = false;
  // Extent seen so far: along the wall's horizontal direction (up x normal) from its anchor,
  // and in height; it grows as more of the wall is seen.
  Eigen::Vector3d anchor_w = Eigen::Vector3d::Zero();
  double along_min = 0.0, along_max = 0.0, z_min = 0.0, z_max = 0.0;
  int observations = 0;
  std::map<std::int64_t, int> votes;  // accumulated label votes (evaluation)
  double Length() const { return along_max - along_min; }
  Eigen::Vector3d Centre(const Eigen::Vector3d& up_w) const;
  // The ends of the seen segment (at the anchor's height).
  std::pair<Eigen::Vector3d, Eigen::Vector3d> SegmentEnds(const Eigen::Vector3d& up_w) const;
};

// A wall plane's horizontal direction, up x normal (the x axis for a horizontal plane).
Eigen::Vector3d AlongWall(const Plane& plane, const Eigen::Vector3d& up_w);

// A map wall moved rigidly by T_a_b (from frame b to a), as the BIM's alignments and loop
// corrections move it (about the world's up, up to a small tilt): the plane and anchor move,
// the extent along the wall keeps its length and the heights shift with the anchor.
MapWall MovedWall(const MapWall& wall, const Pose& T_a_b);

// Which pixels are wall: geometric (depth only, any source), or on labelled frames network (a
// segmentation network's output from the semantic classes alone) or oracle (instance and face
// ids: an upper bound, for comparison only).
enum class SegmenterKind { kGeometric, kNetwork, kOracle };
template <>
struct EnumNames<SegmenterKind> {
  static constexpr std::array<std::pair<SegmenterKind, const char*>, 3> kValues{
      {{SegmenterKind::kGeometric, "geometric"},
       {SegmenterKind::kNetwork, "network"},
       {SegmenterKind::kOracle, "oracle"}}};
};

struct WallsOptions {
  bool enabled = false;  // the mode's, not an option key (left out of VisitFields)
  SegmenterKind segmenter = SegmenterKind::kGeometric;
  NetworkSegmenterOptions network;
  OracleSegmenterOptions oracle;
  GeometricSegmenterOptions geometric;
  WallDetectorOptions detector;
  // Association of an observation (in the world) with a map wall: normals within this angle,
  // planes this close (absolute offset), and segments overlapping or this close along the wall.
  double associate_angle_deg = 8.0;
  double associate_distance_m = 0.15;
  double associate_gap_m = 0.5;
  double wall_sigma_scale = 1.0;       // on the fit's covariance in the factors
  double huber_width = 2.0;            // on the whitened pose-wall residual
  int structural_every_keyframes = 5;  // the structural optimisation's period
  bool track_with_planes = true;       // frame pose optimisation uses walls and floor too
  // Optional point-on-wall factors in the local BA: map points within point_on_wall_band_m of a
  // wall's plane and inside its seen extent are held on it with sigma point_on_wall_sigma_m
  // (the flatness of a built wall, a centimetre or two, plus the points' own error).
  bool point_on_wall = false;
  double point_on_wall_band_m = 0.05;
  double point_on_wall_sigma_m = 0.02;
  std::uint64_t seed = 11;  // segmentation errors and RANSAC
  template <typename V>
  void VisitFields(V& v) {
    v("segmenter", segmenter);
    v("associate_angle_deg", associate_angle_deg);
    v("associate_distance_m", associate_distance_m);
    v("associate_gap_m", associate_gap_m);
    v("wall_sigma_scale", wall_sigma_scale);
    v("huber_width", huber_width);
    v("structural_every_keyframes", structural_every_keyframes);
    v("track_with_planes", track_with_planes);
    v("point_on_wall", point_on_wall);
    v("point_on_wall_band_m", point_on_wall_band_m);
    v("point_on_wall_sigma_m", point_on_wall_sigma_m);
    v("seed", seed);
    v.Section("network", network);
    v.Section("oracle", oracle);
    v.Section("geometric", geometric);
    v.Section("detector", detector);
  }
  std::vector<std::string> Validate() const;
};

// The segmenter WallsOptions::segmenter names (network and oracle need frames with labels).
std::unique_ptr<Segmenter> MakeSegmenter(const WallsOptions& options);

}  // namespace bimslam::slam
