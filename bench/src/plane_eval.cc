#include "bimslam/bench/plane_eval.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace bimslam::bench {
namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return AngleBetween(a, b) / kDegree; }

// Why a plane whose most common vote key is `key` (with `share` of the votes) has no face.
std::string NotAWallLabel(const std::optional<std::int64_t>& key, double share, double min_share) {
  if (!key) return "unlabelled";
  if (*key >= 0) return share < min_share ? "mixed" : "unknown";
  return NonFaceLabelOfVoteKey(*key);
}

// The majority face of a vote map, when it has at least min_share of the votes; otherwise, in
// *why, what the plane is instead.
std::optional<std::pair<WallFace, double>> MajorityFace(const std::map<std::int64_t, int>& votes, double min_share,
                                                        std::string* why) {
  int total = 0, best = 0;
  std::optional<std::int64_t> best_key;
  for (const auto& [key, count] : votes) {
    total += count;
    if (count > best) {  // ties go to the lower key (map order)
      best = count;
      best_key = key;
    }
  }
  const double share = total ? static_cast<double>(best) / total : 0.0;
  const std::optional<WallFace> face = best_key ? WallFaceOfVoteKey(*best_key) : std::nullopt;
  if (!face || share < min_share) {
    *why = NotAWallLabel(best_key, share, min_share);
    return std::nullopt;
  }
  return std::make_pair(*face, share);
}

}  // namespace

std::vector<AsBuiltFace> AsBuiltWallFaces(const scenes::Scene& scene) {
  struct Sum {
    Eigen::Vector3d area_normal = Eigen::Vector3d::Zero(), moment = Eigen::Vector3d::Zero();
    double area = 0.0;
  };
  std::map<WallFace, Sum> sums;
  for (const scenes::Mesh& mesh : scene.meshes) {
    const scenes::SurfaceLabel& l = mesh.label;
    if (l.semantic != SemanticClass::kWall || l.face == 0 || l.wall_index < 0) continue;
    assert(static_cast<size_t>(l.wall_index) < scene.plan.walls.size());
    const Eigen::Vector3d outward = l.face * scene.plan.walls[l.wall_index].normal;
    Sum& s = sums[{static_cast<size_t>(l.wall_index), l.face}];
    for (const auto& t : mesh.triangles) {
      const Eigen::Vector3d a = mesh.positions[t[0]].cast<double>(), b = mesh.positions[t[1]].cast<double>(),
                            c = mesh.positions[t[2]].cast<double>();
      Eigen::Vector3d n2 = (b - a).cross(c - a);  // twice the area, along the normal
      if (n2.dot(outward) < 0.0) n2 = -n2;
      const double area = 0.5 * n2.norm();
      s.area_normal += n2;
      s.moment += area * (a + b + c) / 3.0;
      s.area += area;
    }
  }
  std::vector<AsBuiltFace> faces;
  for (const auto& [key, s] : sums) {
    if (s.area <= 0.0) continue;
    AsBuiltFace f;
    f.face = key;
    f.centroid_w = s.moment / s.area;
    f.plane_w = Plane::FromPointNormal(f.centroid_w, s.area_normal.normalized());
    f.area_m2 = s.area;
    faces.push_back(f);
  }
  return faces;
}

std::optional<WallFace> WallFaceOfVoteKey(std::int64_t key) {
  if (key < 0) return std::nullopt;
  return WallFace{static_cast<size_t>(key / 2), key % 2 ? +1 : -1};
}

std::string NonFaceLabelOfVoteKey(std::int64_t key) {
  const std::int64_t semantic = -2 - key;
  if (key >= 0 || semantic < 0 || semantic >= kSemanticClassCount) return "unknown";
  const auto c = static_cast<SemanticClass>(semantic);
  return c == SemanticClass::kWall ? "wall_edge" : ToString(c);
}

std::vector<std::string> DetectionTolerance::Validate() const {
  std::vector<std::string> problems;
  if (!(noise_per_m >= 0.0)) problems.push_back("noise_per_m must not be negative");
  if (!(band_sigmas > 0.0)) problems.push_back("band_sigmas must be positive");
  if (!(min_offset_m >= 0.0)) problems.push_back("min_offset_m must not be negative");
  if (!(lever_arm_m > 0.0)) problems.push_back("lever_arm_m must be positive");
  if (!(max_angle_deg > 0.0 && max_angle_deg <= 90.0)) problems.push_back("max_angle_deg must be in (0, 90]");
  if (!(min_label_share > 0.0 && min_label_share <= 1.0)) problems.push_back("min_label_share must be in (0, 1]");
  if (!(max_depth_m > 0.0)) problems.push_back("max_depth_m must be positive");
  return problems;
}

double DetectionTolerance::OffsetAt(double z) const {
  return std::max(min_offset_m, band_sigmas * noise_per_m * z * z);
}

double DetectionTolerance::AngleDegAt(double z) const {
  return std::min(max_angle_deg, std::atan(OffsetAt(z) / lever_arm_m) / kDegree);
}

DetectionTolerance DetectionTolerance::For(const sim::DepthImagerProfile& depth, const slam::WallsOptions& walls) {
  DetectionTolerance t;
  t.noise_per_m = depth.NoiseAt1m();
  t.min_offset_m = walls.detector.min_inlier_band_m;
  t.lever_arm_m = 0.5 * std::min(walls.detector.min_length_m, walls.detector.min_height_m);
  t.max_angle_deg = walls.associate_angle_deg;
  const size_t stride = static_cast<size_t>(walls.detector.sample_stride);
  t.min_face_pixels = static_cast<size_t>(walls.detector.min_points) * stride * stride;
  t.max_depth_m = walls.detector.max_depth_m;
  return t;
}

FrameWallTruth CountWallFacePixels(const RgbdFrame& frame, const Pose& T_w_c, double max_depth_m) {
  FrameWallTruth truth;
  truth.t_ns = frame.t_ns;
  truth.T_w_c = T_w_c;
  if (!frame.labels || frame.depth.empty()) return truth;
  const PixelLabels& labels = *frame.labels;
  const size_t n = static_cast<size_t>(frame.depth.width()) * frame.depth.height();
  assert(static_cast<size_t>(labels.wall_index.width()) * labels.wall_index.height() == n);
  const float* depth = frame.depth.data();
  const std::int32_t* wall = labels.wall_index.data();
  const std::int8_t* face = labels.wall_face.data();
  const SemanticClass* semantic = labels.semantic.data();
  for (size_t i = 0; i < n; ++i) {
    if (wall[i] < 0 || face[i] == 0 || semantic[i] != SemanticClass::kWall) continue;
    if (!(std::isfinite(depth[i]) && depth[i] > 0.f && depth[i] <= max_depth_m)) continue;
    ++truth.face_pixels[{static_cast<size_t>(wall[i]), face[i] > 0 ? +1 : -1}];
  }
  return truth;
}

const char* ToString(DetectionOutcomeKind kind) {
  switch (kind) {
    case DetectionOutcomeKind::kTruePositive:
      return "true_positive";
    case DetectionOutcomeKind::kNotAWall:
      return "not_a_wall";
    case DetectionOutcomeKind::kWrongPlane:
      return "wrong_plane";
  }
  return "unknown";
}

WallDetectionScorer::WallDetectionScorer(std::vector<AsBuiltFace> faces, const DetectionTolerance& tolerance)
    : tolerance_(tolerance) {
  assert(tolerance.Validate().empty());
  for (AsBuiltFace& f : faces) faces_.emplace(f.face, std::move(f));
}

void WallDetectionScorer::AddFrame(const FrameWallTruth& truth, const std::vector<slam::DetectedPlane>& detections) {
  ++result_.frames;
  const Pose T_c_w = truth.T_w_c.Inverse();
  std::vector<WallFace> found;
  for (const slam::DetectedPlane& d : detections) {
    if (d.floor) continue;
    DetectionOutcome o;
    o.t_ns = truth.t_ns;
    o.label_share = d.label_share;
    o.depth_m = d.centroid_c.z();
    o.offset_tolerance_m = tolerance_.OffsetAt(o.depth_m);
    o.angle_tolerance_deg = tolerance_.AngleDegAt(o.depth_m);
    const std::optional<WallFace> face = d.label ? WallFaceOfVoteKey(*d.label) : std::nullopt;
    const auto it = face ? faces_.find(*face) : faces_.end();
    if (it == faces_.end() || d.label_share < tolerance_.min_label_share) {
      o.not_a_wall_label = NotAWallLabel(d.label, d.label_share, tolerance_.min_label_share);
      ++result_.not_a_wall_by_label[o.not_a_wall_label];
    } else {
      o.face = face;
      const Plane truth_c = it->second.plane_w.Transformed(T_c_w);
      o.angle_deg = AngleDeg(d.plane_c.normal(), truth_c.normal());
      o.offset_m = std::abs(truth_c.SignedDistance(d.centroid_c));
      const bool agrees = *o.angle_deg <= o.angle_tolerance_deg && *o.offset_m <= o.offset_tolerance_m;
      o.kind = agrees ? DetectionOutcomeKind::kTruePositive : DetectionOutcomeKind::kWrongPlane;
      if (agrees) found.push_back(*face);
    }
    ++result_.detections;
    result_.true_positives += o.kind == DetectionOutcomeKind::kTruePositive;
    result_.not_a_wall += o.kind == DetectionOutcomeKind::kNotAWall;
    result_.wrong_plane += o.kind == DetectionOutcomeKind::kWrongPlane;
    result_.outcomes.push_back(o);
  }
  for (const auto& [face, pixels] : truth.face_pixels) {
    if (pixels < tolerance_.min_face_pixels) continue;
    ++result_.faces_in_view;
    result_.faces_found += std::find(found.begin(), found.end(), face) != found.end();
  }
  if (result_.detections) result_.precision = static_cast<double>(result_.true_positives) / result_.detections;
  if (result_.faces_in_view) result_.recall = static_cast<double>(result_.faces_found) / result_.faces_in_view;
}

MapWallPlaneErrors ScoreMapWallPlanes(const std::vector<slam::MapWall>& walls, const Pose& T_world_map,
                                      const std::vector<AsBuiltFace>& faces, const slam::BimOptions& stability,
                                      double min_label_share) {
  std::map<WallFace, const AsBuiltFace*> by_face;
  for (const AsBuiltFace& f : faces) by_face[f.face] = &f;
  MapWallPlaneErrors out;
  std::vector<double> angles, offsets, stable_angles, stable_offsets;
  for (const slam::MapWall& w : walls) {
    if (w.floor) continue;
    ++out.walls;
    std::string why = "unknown";
    const auto majority = MajorityFace(w.votes, min_label_share, &why);
    const auto it = majority ? by_face.find(majority->first) : by_face.end();
    if (it == by_face.end()) {
      ++out.unlabelled;
      ++out.unlabelled_by_label[why];
      out.unlabelled_walls.push_back({w.id, why, w.observations, w.Length(), slam::IsStable(w, stability), w.votes});
      continue;
    }
    const AsBuiltFace& face = *it->second;
    const Plane plane = w.plane_w.Transformed(T_world_map);
    const Eigen::Vector3d centre = T_world_map * w.Centre(Eigen::Vector3d::UnitZ());
    MapWallPlaneError e;
    e.map_wall = w.id;
    e.face = face.face;
    e.votes = w.votes;
    e.label_share = majority->second;
    e.observations = w.observations;
    e.length_m = w.Length();
    e.stable = slam::IsStable(w, stability);
    e.angle_deg = AngleDeg(plane.normal(), face.plane_w.normal());
    e.offset_m =
        0.5 * (std::abs(face.plane_w.SignedDistance(centre)) + std::abs(plane.SignedDistance(face.centroid_w)));
    angles.push_back(e.angle_deg);
    offsets.push_back(e.offset_m);
    if (e.stable) {
      stable_angles.push_back(e.angle_deg);
      stable_offsets.push_back(e.offset_m);
    }
    out.scored.push_back(e);
  }
  out.angle_deg = Statistics(std::move(angles));
  out.offset_m = Statistics(std::move(offsets));
  out.stable_angle_deg = Statistics(std::move(stable_angles));
  out.stable_offset_m = Statistics(std::move(stable_offsets));
  return out;
}

}  // namespace bimslam::bench
