#include "bimslam/bench/deviations.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <nlohmann/json.hpp>

namespace bimslam::bench {
namespace {

bool SegmentsCross(const Eigen::Vector2d& p, const Eigen::Vector2d& q, const Eigen::Vector2d& a,
                   const Eigen::Vector2d& b) {
  const auto cross = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) { return u.x() * v.y() - u.y() * v.x(); };
  const double d1 = cross(q - p, a - p), d2 = cross(q - p, b - p), d3 = cross(b - a, p - a), d4 = cross(b - a, q - a);
  return d1 * d2 < 0.0 && d3 * d4 < 0.0;
}

// The ends of the part of a placed wall the map saw, in the BIM frame (x, y).
std::pair<Eigen::Vector2d, Eigen::Vector2d> SeenEndsInBim(const PlacedWall& seen) {
  const auto [e0, e1] = seen.wall->SegmentEnds(Eigen::Vector3d::UnitZ());
  return {(seen.T_bim_map * e0).head<2>(), (seen.T_bim_map * e1).head<2>()};
}

}  // namespace

std::optional<PlacedWall> WallInBimFrame(const slam::Result& result, slam::WallId id) {
  if (!result.bim) return std::nullopt;
  for (size_t i = 0; i < result.walls.size(); ++i) {
    if (result.walls[i].id != id) continue;
    const std::optional<Pose> T = slam::BimFrameOfMap(*result.bim, slam::MapOfWall(result, i), /*own_only=*/true);
    if (!T) return std::nullopt;
    return PlacedWall{&result.walls[i], *T};
  }
  return std::nullopt;
}

std::vector<std::string> ViewModel::Validate() const {
  std::vector<std::string> p;
  if (!(half_fov_rad > 0.0 && half_fov_rad < 1.6)) p.push_back("half_fov_rad must be in (0, 1.6)");
  if (!(min_range_m >= 0.0 && max_range_m > min_range_m))
    p.push_back("ranges must satisfy 0 <= min_range_m < max_range_m");
  if (!(min_length_m > 0.0)) p.push_back("min_length_m must be positive");
  return p;
}

std::vector<double> FaceViewSeconds(const bim::Model& model, const StampedTrajectory& T_bim_c, const ViewModel& view) {
  constexpr double kStep = 0.25;  // m between sample points along a face
  const size_t n = model.walls.size();
  std::vector<Eigen::Vector2d> a(n), b(n);
  for (size_t i = 0; i < n; ++i) {
    a[i] = model.walls[i].start.head<2>();
    b[i] = model.walls[i].end.head<2>();
  }
  std::vector<double> seconds(2 * n, 0.0);
  std::vector<int> samples(2 * n);
  for (size_t k = 0; k < T_bim_c.size(); ++k) {
    const double dt = k + 1 < T_bim_c.size() ? std::min(0.5, (T_bim_c[k + 1].t_ns - T_bim_c[k].t_ns) * 1e-9) : 0.0;
    if (!(dt > 0.0)) continue;
    const Pose& T = T_bim_c[k].T_w_c;
    const Eigen::Vector2d c = T.translation().head<2>();
    const Eigen::Vector3d z = T.rotation().col(2);
    if (z.head<2>().norm() < 1e-6) continue;  // looking straight down or up
    const Eigen::Vector2d axis = z.head<2>().normalized();
    std::fill(samples.begin(), samples.end(), 0);
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector2d normal = model.walls[i].normal.head<2>().normalized();
      const int count = std::max(1, static_cast<int>((b[i] - a[i]).norm() / kStep));
      for (int s = 0; s < count; ++s) {
        const Eigen::Vector2d mid = a[i] + (b[i] - a[i]) * ((s + 0.5) / count);
        const int face = normal.dot(c - mid) > 0.0 ? 1 : -1;
        const Eigen::Vector2d p = mid + face * 0.5 * model.walls[i].thickness * normal;
        const Eigen::Vector2d ray = p - c;
        const double range = ray.norm();
        if (range < view.min_range_m || range > view.max_range_m) continue;
        if (std::acos(std::clamp(ray.dot(axis) / range, -1.0, 1.0)) > view.half_fov_rad) continue;
        bool occluded = false;
        for (size_t j = 0; j < n && !occluded; ++j) occluded = j != i && SegmentsCross(c, p, a[j], b[j]);
        if (!occluded) ++samples[2 * i + (face > 0)];
      }
    }
    const int needed = std::max(1, static_cast<int>(std::ceil(view.min_length_m / kStep)));
    for (size_t f = 0; f < 2 * n; ++f) {
      if (samples[f] >= needed) seconds[f] += dt;
    }
  }
  return seconds;
}

const char* ToString(WallDeviation::Status status) {
  switch (status) {
    case WallDeviation::Status::kMatched:
      return "matched";
    case WallDeviation::Status::kSeen:
      return "seen, not matched";
    case WallDeviation::Status::kNotBuilt:
      return "not built?";
    case WallDeviation::Status::kNotInView:
      return "not in view";
  }
  return "?";
}

AsBuilt AsBuiltDeviation(const slam::MapWall& seen, const Plane& planned_face, const Pose& T_bim_map) {
  const Plane as_built = seen.plane_w.Transformed(T_bim_map);
  return {planned_face.SignedDistance(T_bim_map * seen.Centre(Eigen::Vector3d::UnitZ())),
          std::acos(std::clamp(as_built.normal().dot(planned_face.normal()), -1.0, 1.0)) * 180.0 / M_PI};
}

std::vector<WallDeviation> Deviations(const slam::Result& result, const bim::Model& prior,
                                      const StampedTrajectory& T_bim_c, const ViewModel& view, double min_view_s,
                                      const slam::BimOptions& gates) {
  const std::vector<double> seconds = FaceViewSeconds(prior, T_bim_c, view);
  std::vector<WallDeviation> out;
  for (size_t i = 0; i < prior.walls.size(); ++i) {
    const bim::Wall& wall = prior.walls[i];
    WallDeviation d;
    d.bim_wall = wall.id;
    d.face = seconds[2 * i + 1] >= seconds[2 * i] ? 1 : -1;
    d.in_view_s = seconds[2 * i + (d.face > 0)];
    // The wall's last match in a map whose own alignment was confirmed.
    const slam::WallMatch* match = nullptr;
    std::optional<PlacedWall> seen;
    if (result.bim) {
      for (const slam::WallMatch& m : result.bim->matches) {
        if (m.bim_wall != wall.id) continue;
        if (std::optional<PlacedWall> placed = WallInBimFrame(result, m.wall)) {
          match = &m;
          seen = placed;
        }
      }
    }
    if (seen) {
      d.status = WallDeviation::Status::kMatched;
      d.face = match->side;
      d.in_view_s = seconds[2 * i + (d.face > 0)];
      d.map_wall = seen->wall->id;
      const AsBuilt deviation = AsBuiltDeviation(*seen->wall, wall.face(d.face), seen->T_bim_map);
      d.offset_m = deviation.offset_m;
      d.angle_deg = deviation.angle_deg;
    } else if (d.in_view_s >= min_view_s) {
      d.status = WallDeviation::Status::kNotBuilt;
      if (result.bim) {
        for (size_t k = 0; k < result.walls.size(); ++k) {
          const slam::MapWall& w = result.walls[k];
          if (w.floor) continue;
          const std::optional<Pose> T = slam::BimFrameOfMap(*result.bim, slam::MapOfWall(result, k), /*own_only=*/true);
          if (!T) continue;
          const Pose& T_bim_map = *T;
          const auto [e0, e1] = w.SegmentEnds(Eigen::Vector3d::UnitZ());
          const Eigen::Vector3d a = T_bim_map * e0, b = T_bim_map * e1;
          const Eigen::Vector3d dir = wall.direction();
          const double s0 = (a - wall.start).dot(dir), s1 = (b - wall.start).dot(dir);
          const double overlap = std::min(std::max(s0, s1), wall.length()) - std::max(std::min(s0, s1), 0.0);
          if (overlap < 0.3) continue;
          for (int side : {1, -1}) {
            const AsBuilt deviation = AsBuiltDeviation(w, wall.face(side), T_bim_map);
            if (deviation.angle_deg > gates.validation_angle_deg ||
                std::abs(deviation.offset_m) > gates.validation_offset_m) {
              continue;
            }
            d.status = WallDeviation::Status::kSeen;
            d.face = side;
            d.map_wall = w.id;
            d.offset_m = deviation.offset_m;
            d.angle_deg = deviation.angle_deg;
          }
        }
      }
    }
    out.push_back(d);
  }
  return out;
}

std::string DeviationsJson(const std::vector<WallDeviation>& deviations) {
  nlohmann::json j = nlohmann::json::array();
  for (const WallDeviation& d : deviations) {
    nlohmann::json e = {
        {"bim_wall", d.bim_wall}, {"status", ToString(d.status)}, {"face", d.face}, {"in_view_s", d.in_view_s}};
    if (d.map_wall) e["map_wall"] = *d.map_wall;
    if (d.offset_m) e["offset_m"] = *d.offset_m;
    if (d.angle_deg) e["angle_deg"] = *d.angle_deg;
    j.push_back(e);
  }
  return nlohmann::json{{"walls", j}}.dump(2) + "\n";
}

std::vector<bim::PlanMark> DeviationMarks(const std::vector<WallDeviation>& deviations, const bim::Model& prior,
                                          const slam::Result& result) {
  std::vector<bim::PlanMark> marks;
  for (const WallDeviation& d : deviations) {
    const bim::Wall* wall = prior.FindWall(d.bim_wall);
    if (!wall) continue;
    if ((d.status == WallDeviation::Status::kMatched || d.status == WallDeviation::Status::kSeen) && d.map_wall) {
      const std::optional<PlacedWall> seen = WallInBimFrame(result, *d.map_wall);
      if (!seen) continue;
      const auto [e0, e1] = SeenEndsInBim(*seen);
      char text[32];
      std::snprintf(text, sizeof(text), "%+.0f cm", 100.0 * d.offset_m.value_or(0.0));
      const bool matched = d.status == WallDeviation::Status::kMatched;
      marks.push_back({e0, e1,
                       matched ? std::array<std::uint8_t, 3>{30, 90, 220} : std::array<std::uint8_t, 3>{140, 140, 200},
                       text, matched ? "matched (as built)" : "seen, not matched"});
    } else if (d.status == WallDeviation::Status::kNotBuilt) {
      const Eigen::Vector2d shift = 0.5 * wall->thickness * d.face * wall->normal.head<2>();
      marks.push_back(
          {wall->start.head<2>() + shift, wall->end.head<2>() + shift, {220, 30, 30}, "not built?", "not built?"});
    }
  }
  return marks;
}

// The alignment, every match with its score, and per matched BIM wall the as-built deviation
// from the plan (offset along the face normal at the seen wall's centre, and angle).
std::string BimMatchesJson(const slam::Result& result, const bim::Model& prior, const std::vector<std::string>& init) {
  const slam::BimReport& b = *result.bim;
  nlohmann::json j;
  j["init_walls"] = init;
  j["aligned"] = b.aligned;
  j["alignment"] = {{"accepted", b.alignment.accepted},
                    {"residual_m", b.alignment.residual},
                    {"reason", b.alignment.reason},
                    {"rejected_before", b.rejected_alignments},
                    {"carried_over", b.carried_over},
                    {"aligned_near_prior", b.aligned_near_prior},
                    {"refined", b.refined},
                    {"relabelled", b.relabelled},
                    {"yielded", b.yielded},
                    {"maps_placed", b.maps_placed},
                    {"bim_walls", {b.alignment.bim_a, b.alignment.bim_b}},
                    {"rejections", b.rejections}};
  const auto pose_json = [](const Pose& T) {
    return nlohmann::json{{"t", {T.translation().x(), T.translation().y(), T.translation().z()}},
                          {"q_xyzw", {T.quaternion().x(), T.quaternion().y(), T.quaternion().z(), T.quaternion().w()}}};
  };
  if (b.aligned) j["alignment"]["T_map_bim"] = pose_json(b.alignment.T_map_bim);
  // Each map's confirmed alignment, null for a map without one.
  j["map_alignments"] = nlohmann::json::array();
  for (const std::optional<Pose>& T : b.map_alignments)
    j["map_alignments"].push_back(T ? pose_json(*T) : nlohmann::json());
  // Per map, how far its start may be from where the one before put it (null: unbounded).
  j["map_reach_m"] = nlohmann::json::array();
  for (double reach : result.map_reach_m)
    j["map_reach_m"].push_back(std::isfinite(reach) ? nlohmann::json(reach) : nlohmann::json());
  j["matches"] = nlohmann::json::array();
  for (const slam::WallMatch& m : b.matches) {
    nlohmann::json e = {{"map_wall", m.wall},   {"bim_wall", m.bim_wall}, {"face", m.side},
                        {"d_plane", m.d_plane}, {"d_lat", m.d_lat},       {"score", m.score}};
    const bim::Wall* w = prior.FindWall(m.bim_wall);
    const std::optional<PlacedWall> seen = WallInBimFrame(result, m.wall);
    if (w && seen) {
      const AsBuilt deviation = AsBuiltDeviation(*seen->wall, w->face(m.side), seen->T_bim_map);
      e["deviation"] = {{"offset_m", deviation.offset_m}, {"angle_deg", deviation.angle_deg}};
      const auto [e0, e1] = SeenEndsInBim(*seen);
      e["seen_ends_bim"] = {{e0.x(), e0.y()}, {e1.x(), e1.y()}};
    }
    j["matches"].push_back(e);
  }
  j["floor_map_walls"] = b.floor_walls;
  j["revoked"] = nlohmann::json::array();
  for (const auto& [m, angle_deg] : b.revoked) {
    j["revoked"].push_back({{"map_wall", m.wall},
                            {"bim_wall", m.bim_wall},
                            {"face", m.side},
                            {"d_plane", m.d_plane},
                            {"d_lat", m.d_lat},
                            {"score", m.score},
                            {"angle_deg", angle_deg}});
  }
  return j.dump(2) + "\n";
}

}  // namespace bimslam::bench
