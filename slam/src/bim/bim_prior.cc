#include "bimslam/slam/bim_prior.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace bimslam::slam {
namespace {

const Eigen::Vector3d kUp = Eigen::Vector3d::UnitZ();  // the map is gravity-aligned

double FaceLength(const BimFace& f) { return (f.end - f.start).head<2>().norm(); }

// Where p lies along the face's line, from its start (m).
double Along(const BimFace& f, const Eigen::Vector3d& p) {
  return (p - f.start).head<2>().dot((f.end - f.start).head<2>()) / std::max(FaceLength(f), 1e-9);
}

// How far a point lies beyond the face's segment, along the face.
double Beyond(const BimFace& f, const Eigen::Vector3d& p) {
  const double s = Along(f, p);
  return std::max({0.0, -s, s - FaceLength(f)});
}

}  // namespace

bool IsStable(const MapWall& w, const BimOptions& o) {
  return !w.floor && w.observations >= o.min_observations && w.Length() >= o.min_length_m;
}

std::vector<std::string> BimOptions::Validate() const {
  std::vector<std::string> p;
  if (enabled && init_walls.size() != 2) p.push_back("init_walls must name two BIM walls");
  if (!(tau_perpendicular > 0.0 && tau_perpendicular < 0.8)) p.push_back("tau_perpendicular must be in (0, 0.8) rad");
  if (!(tau_init > 0.0)) p.push_back("tau_init must be positive");
  if (!(tau_p > 0.0)) p.push_back("tau_p must be positive");
  if (!(tau_c > 0.0)) p.push_back("tau_c must be positive");
  if (!(alpha >= 0.0 && alpha <= 1.0)) p.push_back("alpha must be in [0, 1]");
  if (!(beta > 0.0)) p.push_back("beta must be positive");
  if (!(score_floor > 0.0)) p.push_back("score_floor must be positive");
  if (!(huber_width > 0.0)) p.push_back("huber_width must be positive");
  if (!(revoke_angle_deg > 0.0 && revoke_angle_deg < 90.0)) p.push_back("revoke_angle_deg must be in (0, 90)");
  if (revoke_after < 0) p.push_back("revoke_after must be non-negative");
  if (min_observations < 1) p.push_back("min_observations must be >= 1");
  if (!(min_length_m >= 0.0)) p.push_back("min_length_m must be >= 0");
  if (validation_walls < 0) p.push_back("validation_walls must be >= 0");
  if (!(prior_drift >= 0.0 && prior_drift < 1.0)) p.push_back("prior_drift must be in [0, 1)");
  if (!(relabel_margin_m >= 0.0)) p.push_back("relabel_margin_m must be >= 0");
  if (!(relabel_margin_share >= 0.0 && relabel_margin_share < 1.0))
    p.push_back("relabel_margin_share must be in [0, 1)");
  return p;
}

BimOptions BimOptions::Paper() {
  BimOptions o;
  o.validation_walls = 0;
  o.unambiguous_later_maps = false;
  o.carry_over = false;
  o.align_near_prior = false;
  o.refine = false;
  o.relabel_coplanar = false;
  o.share_unseen_holder = false;
  o.revoke_after = 0;
  o.floor = false;
  o.merge_maps = false;
  return o;
}

std::vector<BimFace> FacesOf(const bim::Model& model) {
  std::vector<BimFace> faces;
  for (const bim::Wall& w : model.walls) {
    for (int side : {1, -1}) {
      BimFace f;
      f.wall_id = w.id;
      f.side = side;
      f.plane = w.face(side);
      const Eigen::Vector3d shift = w.normal * (0.5 * w.thickness * side);
      f.start = w.start + shift;
      f.end = w.end + shift;
      f.height = w.height;
      for (const bim::Opening& o : w.openings) {
        if (o.sill < 0.5) f.passages.emplace_back(o.offset, o.offset + o.width);
      }
      faces.push_back(f);
    }
  }
  return faces;
}

double FloorElevation(const bim::Model& model) {
  double z = std::numeric_limits<double>::infinity();
  for (const bim::Wall& w : model.walls) z = std::min(z, w.base_elevation());
  return std::isfinite(z) ? z : 0.0;
}

int CamerasInWalls(const std::vector<BimFace>& faces, const std::vector<Eigen::Vector3d>& cameras_map,
                   const Pose& T_bim_map, double margin) {
  if (faces.empty()) return 0;
  Eigen::Vector2d lo = faces.front().start.head<2>(), hi = lo;
  for (const BimFace& f : faces) {
    lo = lo.cwiseMin(f.start.head<2>()).cwiseMin(f.end.head<2>());
    hi = hi.cwiseMax(f.start.head<2>()).cwiseMax(f.end.head<2>());
  }
  int n = 0;
  for (const Eigen::Vector3d& camera_map : cameras_map) {
    const Eigen::Vector3d c = T_bim_map * camera_map;
    const Eigen::Vector2d p = c.head<2>();
    if ((p.array() < lo.array() - margin).any() || (p.array() > hi.array() + margin).any()) {
      ++n;
      continue;
    }
    bool inside = false;
    for (size_t i = 0; i + 1 < faces.size() && !inside; ++i) {
      const BimFace& a = faces[i];
      const BimFace& b = faces[i + 1];
      if (a.wall_id != b.wall_id || a.side != 1 || b.side != -1) continue;                 // the two faces of one wall
      if (a.plane.SignedDistance(c) >= 0.0 || b.plane.SignedDistance(c) >= 0.0) continue;  // not between them
      const Eigen::Vector2d d = (a.end - a.start).head<2>();
      const double length = d.norm();
      const double s = (p - a.start.head<2>()).dot(d) / std::max(length, 1e-9);
      if (s < 0.0 || s > length) continue;
      bool passage = false;
      for (const auto& [s0, s1] : a.passages) passage = passage || (s >= s0 && s <= s1);
      inside = !passage;
    }
    n += inside ? 1 : 0;
  }
  return n;
}

BimFace Transformed(const BimFace& f, const Pose& T) {
  BimFace out = f;
  out.plane = f.plane.Transformed(T);
  out.start = T * f.start;
  out.end = T * f.end;
  return out;
}

namespace {

// The map's floor wall seen most often, or nullptr.
const MapWall* FloorOf(const std::vector<MapWall>& map_walls) {
  const MapWall* floor = nullptr;
  for (const MapWall& w : map_walls) {
    if (w.floor && (!floor || w.observations > floor->observations)) floor = &w;
  }
  return floor;
}

struct PairFit {
  Pose T_map_bim;
  double residual = 0.0;
};

// T_map_bim putting faces f[0], f[1] on map walls m[0], m[1]: yaw by least squares over both
// normal pairs (horizontal parts), horizontal translation from the two planes, height from the
// floor (or the walls' lowest seen points) on the BIM's floor level. nullopt when a face turns
// more than tau_perpendicular from its wall under that yaw, or the planes do not cross.
std::optional<PairFit> FitPair(const MapWall* const m[2], const BimFace* const f[2], const MapWall* floor,
                               double bim_floor_z, double tau_perpendicular) {
  double sin_sum = 0.0, cos_sum = 0.0;
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector2d b = f[k]->plane.normal().head<2>(), n = m[k]->plane_w.normal().head<2>();
    sin_sum += b.x() * n.y() - b.y() * n.x();
    cos_sum += b.dot(n);
  }
  const double yaw = std::atan2(sin_sum, cos_sum);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, kUp).toRotationMatrix();
  for (int k = 0; k < 2; ++k) {
    if (!(AngleBetween(R * f[k]->plane.normal(), m[k]->plane_w.normal()) < tau_perpendicular)) return std::nullopt;
  }
  // Horizontal translation: each face's points onto its map wall's plane.
  Eigen::Matrix2d A;
  Eigen::Vector2d rhs;
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector3d& n = m[k]->plane_w.normal();
    A.row(k) = n.head<2>().transpose();
    rhs(k) = -m[k]->plane_w.d() - n.dot(R * f[k]->start);
  }
  if (std::abs(A.determinant()) < 1e-3) return std::nullopt;
  const Eigen::Vector2d t_xy = A.colPivHouseholderQr().solve(rhs);
  const double map_floor =
      floor ? -floor->plane_w.d() / floor->plane_w.normal().z() : std::min(m[0]->z_min, m[1]->z_min);
  PairFit fit;
  fit.T_map_bim = Pose(R, Eigen::Vector3d(t_xy.x(), t_xy.y(), map_floor - bim_floor_z));
  // Residual: how far the seen segments reach beyond the planned ones, and how far the seen
  // walls' centres sit off the planned faces.
  double sum2 = 0.0;
  for (int k = 0; k < 2; ++k) {
    const BimFace face_map = Transformed(*f[k], fit.T_map_bim);
    const auto [e0, e1] = m[k]->SegmentEnds(kUp);
    const double beyond = std::max(Beyond(face_map, e0), Beyond(face_map, e1));
    const double offset = face_map.plane.SignedDistance(m[k]->Centre(kUp));
    sum2 += beyond * beyond + offset * offset;
  }
  fit.residual = std::sqrt(sum2 / 2.0);
  return fit;
}

bool Rejected(const std::vector<std::pair<WallId, WallId>>& rejected, WallId a, WallId b) {
  return std::find(rejected.begin(), rejected.end(), std::make_pair(a, b)) != rejected.end();
}

bool Perpendicular(const MapWall& a, const MapWall& b, double tau) {
  return std::abs(AngleBetween(a.plane_w.normal(), b.plane_w.normal()) - M_PI / 2) < tau;
}

std::vector<const MapWall*> StableOf(const std::vector<MapWall>& map_walls, const BimOptions& o) {
  std::vector<const MapWall*> stable;
  for (const MapWall& w : map_walls) {
    if (IsStable(w, o)) stable.push_back(&w);
  }
  return stable;
}

// Calls fn(i, j) for every pair of stable walls perpendicular within tau and not rejected.
template <typename Fn>
void ForEachPerpendicularPair(const std::vector<const MapWall*>& stable,
                              const std::vector<std::pair<WallId, WallId>>& rejected, double tau, Fn&& fn) {
  for (size_t i = 0; i < stable.size(); ++i) {
    for (size_t j = i + 1; j < stable.size(); ++j) {
      if (Rejected(rejected, stable[i]->id, stable[j]->id) || !Perpendicular(*stable[i], *stable[j], tau)) continue;
      fn(i, j);
    }
  }
}

// The fit of map walls m[0], m[1] to faces f[0], f[1] as the result so far.
void Record(const PairFit& fit, const MapWall* const m[2], const BimFace* const f[2], AlignmentResult* r) {
  r->T_map_bim = fit.T_map_bim;
  r->residual = fit.residual;
  r->wall_a = m[0]->id;
  r->wall_b = m[1]->id;
  r->side_a = f[0]->side;
  r->side_b = f[1]->side;
  r->bim_a = f[0]->wall_id;
  r->bim_b = f[1]->wall_id;
}

// A search's end: the best placement found is accepted or not by tau_init; with none found, the
// reason when every placement that fitted was refused (`refused` of them) for the cameras it
// puts in walls.
void Conclude(bool found, int refused, double tau_init, AlignmentResult* r) {
  if (found) {
    r->accepted = r->residual <= tau_init;
    r->reason = r->accepted ? "" : "residual above tau_init";
  } else if (refused > 0) {
    r->reason = "every placement of the named pair puts keyframes inside planned walls or outside the building (" +
                std::to_string(refused) + " refused)";
  }
}

}  // namespace

AlignmentResult AlignToBim(const std::vector<MapWall>& map_walls, const std::vector<BimFace>& faces,
                           const BimOptions& o, double bim_floor_z,
                           const std::vector<std::pair<WallId, WallId>>& rejected,
                           const std::vector<Eigen::Vector3d>& cameras_map) {
  AlignmentResult best;
  best.reason = "no pair of stable map walls perpendicular within tau_perpendicular yet";
  if (o.init_walls.size() != 2) {
    best.reason = "init_walls must name two walls";
    return best;
  }
  std::vector<const BimFace*> named[2];
  for (const BimFace& f : faces) {
    for (int k = 0; k < 2; ++k) {
      if (f.wall_id == o.init_walls[k]) named[k].push_back(&f);
    }
  }
  if (named[0].empty() || named[1].empty()) {
    best.reason = "an initial-alignment wall is not in the BIM prior";
    return best;
  }
  const std::vector<const MapWall*> stable = StableOf(map_walls, o);
  const MapWall* floor = FloorOf(map_walls);
  double best_residual = std::numeric_limits<double>::infinity();
  int impossible = 0;  // placements refused for the cameras they put in walls
  ForEachPerpendicularPair(stable, rejected, o.tau_perpendicular, [&](size_t i, size_t j) {
    const MapWall& wi = *stable[i];
    const MapWall& wj = *stable[j];
    for (int pairing = 0; pairing < 2; ++pairing) {
      const MapWall* const m[2] = {pairing == 0 ? &wi : &wj, pairing == 0 ? &wj : &wi};
      for (const BimFace* fa : named[0]) {
        for (const BimFace* fb : named[1]) {
          const BimFace* const f[2] = {fa, fb};
          const std::optional<PairFit> fit = FitPair(m, f, floor, bim_floor_z, o.tau_perpendicular);
          if (!fit || !(fit->residual < best_residual)) continue;
          if (CamerasInWalls(faces, cameras_map, fit->T_map_bim.Inverse()) > 0) {  // an impossible placement
            ++impossible;
            continue;
          }
          best_residual = fit->residual;
          Record(*fit, m, f, &best);
        }
      }
    }
  });
  Conclude(std::isfinite(best_residual), impossible, o.tau_init, &best);
  return best;
}

namespace {

// PlacementSupport over walls already known stable.
int SupportOf(const std::vector<const MapWall*>& stable, const std::vector<BimFace>& faces, const Pose& T_map_bim,
              const BimOptions& o) {
  std::vector<BimFace> faces_map;
  faces_map.reserve(faces.size());
  for (const BimFace& f : faces) faces_map.push_back(Transformed(f, T_map_bim));
  int support = 0;
  for (const MapWall* w : stable) {
    for (const BimFace& f : faces_map) {
      if (SupportsAlignment(*w, f, o)) {
        ++support;
        break;
      }
    }
  }
  return support;
}

}  // namespace

int PlacementSupport(const std::vector<MapWall>& map_walls, const std::vector<BimFace>& faces, const Pose& T_map_bim,
                     const BimOptions& o) {
  return SupportOf(StableOf(map_walls, o), faces, T_map_bim, o);
}

int LookAlikeSupport(const std::vector<MapWall>& map_walls, const std::vector<BimFace>& faces,
                     const AlignmentResult& alignment, const BimOptions& o, double bim_floor_z,
                     const std::vector<Eigen::Vector3d>& cameras_map) {
  const MapWall* m[2] = {nullptr, nullptr};
  for (const MapWall& w : map_walls) {
    if (w.id == alignment.wall_a) m[0] = &w;
    if (w.id == alignment.wall_b) m[1] = &w;
  }
  if (!m[0] || !m[1]) return -1;
  const MapWall* floor = FloorOf(map_walls);
  const std::vector<const MapWall*> stable = StableOf(map_walls, o);
  const Pose T_bim_map = alignment.T_map_bim.Inverse();
  // Where the alignment puts the map's cameras (its origin when none is given).
  const std::vector<Eigen::Vector3d> probes =
      cameras_map.empty() ? std::vector<Eigen::Vector3d>{Eigen::Vector3d::Zero()} : cameras_map;
  int best = -1;
  for (const BimFace& fa : faces) {
    for (const BimFace& fb : faces) {
      if (fa.wall_id == fb.wall_id) continue;
      const BimFace* const f[2] = {&fa, &fb};
      const std::optional<PairFit> fit = FitPair(m, f, floor, bim_floor_z, o.tau_perpendicular);
      if (!fit || fit->residual > o.tau_init) continue;
      // The same placement (within the validation's gates) is not a look-alike of itself.
      const Pose T_bim_map_other = fit->T_map_bim.Inverse();
      double moved = 0.0;
      for (const Eigen::Vector3d& c : probes)
        moved = std::max(moved, (T_bim_map_other * c - T_bim_map * c).head<2>().norm());
      if (moved <= o.validation_offset_m) continue;
      if (CamerasInWalls(faces, cameras_map, T_bim_map_other) > 0) continue;  // an impossible placement
      best = std::max(best, SupportOf(stable, faces, fit->T_map_bim, o));
    }
  }
  return best;
}

bool LiesOnPlane(const MapWall& wall, const Plane& plane, const BimOptions& o) {
  return AngleBetween(wall.plane_w.normal(), plane.normal()) <= o.validation_angle_deg * (M_PI / 180.0) &&
         std::abs(plane.SignedDistance(wall.Centre(kUp))) <= o.validation_offset_m;
}

bool SupportsAlignment(const MapWall& wall, const BimFace& face_map, const BimOptions& o) {
  return LiesOnPlane(wall, face_map.plane, o) && LateralOverlapGap(wall, face_map) <= o.validation_offset_m + 0.5;
}

std::optional<Pose> RefineAlignment(const std::vector<MapWall>& map_walls, const std::vector<BimFace>& faces,
                                    const Pose& T_map_bim, const BimOptions& o) {
  const std::vector<const MapWall*> stable = StableOf(map_walls, o);
  Pose T = T_map_bim;
  const auto J = [](const Eigen::Vector2d& v) { return Eigen::Vector2d(-v.y(), v.x()); };  // v turned by +90 deg
  for (int iteration = 0; iteration < 3; ++iteration) {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    Eigen::Matrix2d normals = Eigen::Matrix2d::Zero();
    int pairs = 0;
    std::vector<BimFace> faces_T;
    faces_T.reserve(faces.size());
    for (const BimFace& f : faces) faces_T.push_back(Transformed(f, T));
    for (const MapWall* w : stable) {
      const BimFace* face = nullptr;
      double nearest = std::numeric_limits<double>::infinity();
      for (const BimFace& fm : faces_T) {
        if (!SupportsAlignment(*w, fm, o)) continue;
        const double offset = std::abs(fm.plane.SignedDistance(w->Centre(kUp)));
        if (offset < nearest) {
          nearest = offset;
          face = &fm;
        }
      }
      if (!face) continue;
      const BimFace& face_map = *face;
      // Residuals at the correction (theta, t) applied in the map frame, linearised at zero:
      // distance  r_d = n.(c - p) + theta (J n).c - n.t;  turn  r_a = lever (phi0 - theta).
      const Eigen::Vector2d n = face_map.plane.normal().head<2>().normalized();
      const Eigen::Vector3d c3 = w->Centre(kUp);
      const Eigen::Vector2d c = c3.head<2>();
      const double r_d = face_map.plane.SignedDistance(c3);
      const Eigen::Vector3d a_d(J(n).dot(c), -n.x(), -n.y());
      const Eigen::Vector2d m = w->plane_w.normal().head<2>().normalized();
      const double phi0 = std::atan2(n.x() * m.y() - n.y() * m.x(), n.dot(m));
      const double lever = std::max(w->Length(), o.min_length_m) / std::sqrt(12.0);
      const double r_a = lever * phi0;
      const Eigen::Vector3d a_a(-lever, 0.0, 0.0);
      H += a_d * a_d.transpose() + a_a * a_a.transpose();
      g += a_d * r_d + a_a * r_a;
      normals += n * n.transpose();
      ++pairs;
    }
    // Two face directions at least, well apart: the translation is fixed in both axes.
    if (pairs < 2 || normals.determinant() < 0.05 * std::pow(normals.trace() / 2.0, 2)) return std::nullopt;
    const Eigen::Vector3d step = -H.ldlt().solve(g);
    const Pose correction(Eigen::AngleAxisd(step(0), kUp).toRotationMatrix(), Eigen::Vector3d(step(1), step(2), 0.0));
    T = correction * T;
  }
  // How far the correction moves the walls' placement in the BIM (at their mean centre).
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const MapWall* w : stable) centre += w->Centre(kUp) / static_cast<double>(stable.size());
  if (((T.Inverse() * centre) - (T_map_bim.Inverse() * centre)).head<2>().norm() > o.validation_offset_m)
    return std::nullopt;
  return T;
}

AlignmentResult AlignNearPrior(const std::vector<MapWall>& map_walls, const std::vector<BimFace>& faces,
                               const BimOptions& o, double bim_floor_z, const AlignmentPrior& prior,
                               const std::vector<std::pair<WallId, WallId>>& rejected,
                               const std::vector<Eigen::Vector3d>& cameras_map) {
  AlignmentResult best;
  best.reason = "no pair of stable map walls perpendicular within tau_perpendicular near the prior yet";
  const double radius = std::max(prior.radius_m, o.validation_offset_m);
  std::vector<BimFace> faces_prior;
  faces_prior.reserve(faces.size());
  for (const BimFace& f : faces) faces_prior.push_back(Transformed(f, prior.T_map_bim));
  const std::vector<const MapWall*> stable = StableOf(map_walls, o);
  const MapWall* floor = FloorOf(map_walls);
  // Each stable wall's candidate faces: turned from it by no more than the gyro's error allows
  // (tau_perpendicular, as the pair's fit), and within the prior's reach of it.
  std::vector<std::vector<int>> candidates(stable.size());
  for (size_t i = 0; i < stable.size(); ++i) {
    const MapWall& w = *stable[i];
    for (int k = 0; k < static_cast<int>(faces.size()); ++k) {
      const BimFace& f = faces_prior[k];
      if (AngleBetween(w.plane_w.normal(), f.plane.normal()) >= o.tau_perpendicular) continue;
      if (std::abs(f.plane.SignedDistance(w.Centre(kUp))) > radius + o.validation_offset_m) continue;
      if (LateralOverlapGap(w, f) > radius + o.validation_offset_m) continue;
      candidates[i].push_back(k);
    }
  }
  // Where the prior puts the map's first camera (its origin when none is given), in the BIM.
  const Eigen::Vector3d anchor_map = cameras_map.empty() ? Eigen::Vector3d::Zero() : cameras_map.front();
  const Eigen::Vector3d anchor_prior = prior.T_map_bim.Inverse() * anchor_map;
  int best_support = -1;
  double best_moved = std::numeric_limits<double>::infinity();
  int impossible = 0;  // placements refused for the cameras they put in walls
  ForEachPerpendicularPair(stable, rejected, o.tau_perpendicular, [&](size_t i, size_t j) {
    const MapWall& wi = *stable[i];
    const MapWall& wj = *stable[j];
    for (int fa : candidates[i]) {
      for (int fb : candidates[j]) {
        if (faces[fa].wall_id == faces[fb].wall_id) continue;
        const MapWall* const m[2] = {&wi, &wj};
        const BimFace* const f[2] = {&faces[fa], &faces[fb]};
        const std::optional<PairFit> fit = FitPair(m, f, floor, bim_floor_z, o.tau_perpendicular);
        if (!fit || fit->residual > o.tau_init) continue;
        const double moved = ((fit->T_map_bim.Inverse() * anchor_map) - anchor_prior).head<2>().norm();
        if (moved > radius) continue;
        // The other stable walls the placement puts on planned faces.
        int support = 0;
        for (size_t k = 0; k < stable.size(); ++k) {
          if (k == i || k == j) continue;
          for (int c : candidates[k]) {
            if (SupportsAlignment(*stable[k], Transformed(faces[c], fit->T_map_bim), o)) {
              ++support;
              break;
            }
          }
        }
        if (support < best_support || (support == best_support && !(moved < best_moved))) continue;
        if (CamerasInWalls(faces, cameras_map, fit->T_map_bim.Inverse()) > 0) {  // an impossible placement
          ++impossible;
          continue;
        }
        best_support = support;
        best_moved = moved;
        Record(*fit, m, f, &best);
      }
    }
  });
  Conclude(best_support >= 0, impossible, o.tau_init, &best);
  return best;
}

double LateralCentroidDistance(const MapWall& wall, const BimFace& face) {
  const Eigen::Vector3d dc = wall.Centre(kUp) - face.Centroid();
  const double across = dc.dot(wall.plane_w.normal());
  return std::sqrt(std::max(0.0, dc.squaredNorm() - across * across));
}

double LateralOverlapGap(const MapWall& wall, const BimFace& face) {
  const auto [e0, e1] = wall.SegmentEnds(kUp);
  return std::max(Beyond(face, e0), Beyond(face, e1));
}

double AlongOverlap(const MapWall& a, const MapWall& b) {
  const Eigen::Vector3d along = AlongWall(a.plane_w, kUp);
  const auto [e0, e1] = b.SegmentEnds(kUp);
  const double s0 = along.dot(e0 - a.anchor_w), s1 = along.dot(e1 - a.anchor_w);
  return std::min(std::max(s0, s1), a.along_max) - std::max(std::min(s0, s1), a.along_min);
}

double CoveredLength(const MapWall& wall, const BimFace& face) {
  const auto [e0, e1] = wall.SegmentEnds(kUp);
  const double a = Along(face, e0), b = Along(face, e1);
  return std::max(0.0, std::min(std::max(a, b), FaceLength(face)) - std::max(std::min(a, b), 0.0));
}

void SeenPoints::Add(const Eigen::Vector3d& p, double weight) {
  points.push_back(p);
  weights.push_back(weight);
  total += weight;
}

double SupportOn(const SeenPoints& seen, const BimFace& face) {
  const double length = FaceLength(face);
  double support = 0.0;
  for (size_t i = 0; i < seen.points.size(); ++i) {
    const double s = Along(face, seen.points[i]);
    if (s >= 0.0 && s <= length) support += seen.weights[i];
  }
  return support;
}

bool OnOnePlane(const BimFace& a, const BimFace& b) {
  constexpr double kOffsetM = 0.01, kAngleRad = 0.5 * M_PI / 180.0;
  return AngleBetween(a.plane.normal(), b.plane.normal()) <= kAngleRad &&
         std::abs(a.plane.SignedDistance(b.start)) <= kOffsetM && std::abs(a.plane.SignedDistance(b.end)) <= kOffsetM;
}

WallMatch ScoreMatch(const MapWall& wall, const BimFace& f, const BimOptions& o) {
  const double d_plane = Ominus(wall.plane_w, f.plane).norm();
  const double d_lat =
      o.lateral == LateralTerm::kOverlap ? LateralOverlapGap(wall, f) : LateralCentroidDistance(wall, f);
  return WallMatch{wall.id, f.wall_id, f.side,
                   d_plane, d_lat,     o.alpha * d_plane / o.tau_p + (1.0 - o.alpha) * d_lat / o.tau_c};
}

std::optional<WallMatch> MatchWall(const MapWall& wall, const std::vector<BimFace>& faces_map,
                                   const std::vector<bool>& taken, const BimOptions& o, int* face_index) {
  const auto is_taken = [&](int i) { return !taken.empty() && taken[i]; };
  // The lowest score over the faces that pass the gates, the taken ones included or not.
  const auto best_of = [&](bool include_taken, int* index) {
    std::optional<WallMatch> best;
    for (int i = 0; i < static_cast<int>(faces_map.size()); ++i) {
      if (!include_taken && is_taken(i)) continue;
      const BimFace& f = faces_map[i];
      if (Ominus(wall.plane_w, f.plane).norm() > o.tau_p) continue;
      const WallMatch m = ScoreMatch(wall, f, o);
      if (m.d_lat > o.tau_c) continue;
      if (!best || m.score < best->score) {
        best = m;
        *index = i;
      }
    }
    return best;
  };
  int index = -1;
  if (o.taken_best == TakenBest::kWait) {
    const std::optional<WallMatch> best = best_of(true, &index);
    if (!best || is_taken(index)) return std::nullopt;
    if (face_index) *face_index = index;
    return best;
  }
  const std::optional<WallMatch> best = best_of(false, &index);
  if (best && face_index) *face_index = index;
  return best;
}

}  // namespace bimslam::slam
