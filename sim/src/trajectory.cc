#include "bimslam/sim/trajectory.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <set>

#include "bimslam/bim/perturb.h"
#include "bimslam/core/input_error.h"

namespace bimslam::sim {
namespace {

constexpr double kGravity = 9.81;
constexpr double kAccel = 0.35;                  // m/s^2, peak along-path acceleration of a speed ramp
constexpr double kRampK = 2.0 * kAccel / 1.875;  // v1^2 - v0^2 = kRampK * ramp length
constexpr double kSharpTurn = 1.75;              // rad: sharper corners are stops with a turn on the spot
constexpr double kMinBlendSpeed = 0.12;          // m/s: tighter corners (at peak_turn_rate) are stops
constexpr double kClearance = 0.32;              // m kept from the walls by the corner blends
constexpr double kMinCut = 0.08;                 // m: smaller blends are stops instead
constexpr double kGazeStep = 0.25;               // s between the gaze seek's B-spline knots
constexpr double kRefSpeed = 0.45;               // m/s at which bob and sway have their amplitudes
constexpr double kHandheldSpeed = 0.6;           // m/s
constexpr double kMinCruise = 0.15;              // m/s, WalkFor's slowest cruise
constexpr double kPauseFraction = 0.2;           // of WalkFor's time, left for pauses when it can be
constexpr double kMaxRun = 10.0;                 // m walked without a pause, where a straight allows one
constexpr int kBlendNodes = 32;
constexpr double kMinRamp = 1.0;    // s: shortest speed ramp
constexpr double kEndRoom = 0.1;    // m: a cut this close after a blend makes its corner a stop
constexpr double kTurnRamp = 1.0;   // s over which a turn on the spot or a look-around's rate rises (and falls)
constexpr double kBlendRamp = 0.3;  // of a corner blend's length, over which its curvature rises (and falls)
constexpr double kMinRound = 1.6;   // m: the smallest side of a room's round (WalkThroughSpaces)
constexpr double kMaxRound = 3.0;   // m: the largest

// Quintic ease 0 -> 1 on [0, 1] with zero first and second derivatives at both ends.
struct Ease {
  double h, dh, ddh;
};
Ease QuinticEase(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  const double t2 = tau * tau, t3 = t2 * tau;
  return {t3 * (10.0 - 15.0 * tau + 6.0 * t2), 30.0 * t2 * (1.0 - 2.0 * tau + t2),
          60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2)};
}
// Integral of the ease from 0 to tau (1/2 at tau = 1).
double QuinticEaseIntegral(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  const double t4 = tau * tau * tau * tau;
  return t4 * (2.5 - 3.0 * tau + tau * tau);
}

// A turn's ease 0 -> 1 on [0, 1]. Its rate rises over the first fraction `ramp` (in (0, 0.5])
// by a quintic ease, so that the angular acceleration and its derivative are continuous too,
// holds, and falls over the last `ramp` the same way. The peak rate is 1 / (1 - ramp) times the
// mean: a person turns at a steady rate once under way, not with a single peak.
Ease TurnEase(double tau, double ramp) {
  tau = std::clamp(tau, 0.0, 1.0);
  if (tau > 0.5) {
    const Ease mirror = TurnEase(1.0 - tau, ramp);
    return {1.0 - mirror.h, mirror.dh, -mirror.ddh};
  }
  const double c = 1.0 / (1.0 - ramp);
  if (tau < ramp) {
    const Ease rate = QuinticEase(tau / ramp);
    return {c * ramp * QuinticEaseIntegral(tau / ramp), c * rate.h, c * rate.dh / ramp};
  }
  return {c * (0.5 * ramp + (tau - ramp)), c, 0.0};
}
constexpr double kBlendPeak = 1.0 / (1.0 - kBlendRamp);  // a blend's peak curvature over its mean

// How long a turn by `angle` takes at `rate` (rad/s) with ramps of kTurnRamp, and the fraction
// of it each ramp takes (TurnEase). A turn too small to reach the rate ramps up and down only.
double TurnSeconds(double angle, double rate) { return std::max(std::abs(angle) / rate + kTurnRamp, 2.0 * kTurnRamp); }
double TurnRampFraction(double duration) { return std::min(0.5, kTurnRamp / duration); }

double WrapAngle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

Eigen::Vector2d Heading(double a) { return {std::cos(a), std::sin(a)}; }

// Body (x forward, y left, z up) to OpenCV camera (x right, y down, z forward).
Eigen::Matrix3d BodyToCamera() {
  Eigen::Matrix3d R;
  R.col(0) = -Eigen::Vector3d::UnitY();
  R.col(1) = -Eigen::Vector3d::UnitZ();
  R.col(2) = Eigen::Vector3d::UnitX();
  return R;
}

using Piece = Trajectory::Piece;

// 8-point Gauss-Legendre on [0, 1].
constexpr double kGaussX[8] = {0.019855071751231856, 0.10166676129318664, 0.2372337950418355, 0.4082826787521751,
                               0.5917173212478249,   0.7627662049581645,  0.8983332387068134, 0.9801449282487681};
constexpr double kGaussW[8] = {0.05061426814518813, 0.11119051722668724, 0.15685332293894363, 0.18134189168918100,
                               0.18134189168918100, 0.15685332293894363, 0.11119051722668724, 0.05061426814518813};

// Blend heading at fraction x of its full length: heading0 + turn * ease(x), so the curvature
// turn * ease'(x) / length rises from and falls back to zero.
Eigen::Vector2d BlendDisplacement(const Piece& b, double x0, double x1) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  const double h = x1 - x0;
  for (int k = 0; k < 8; ++k)
    sum += kGaussW[k] * Heading(b.heading0 + b.turn * TurnEase(x0 + h * kGaussX[k], kBlendRamp).h);
  return b.full_length * h * sum;
}

Piece MakeBlend(const Eigen::Vector2d& start, double heading0, double turn, double full_length, double s0) {
  Piece b;
  b.s0 = s0;
  b.start = start;
  b.heading0 = heading0;
  b.turn = turn;
  b.full_length = b.length = full_length;
  b.table.resize(kBlendNodes + 1);
  b.table[0] = start;
  for (int j = 0; j < kBlendNodes; ++j) {
    b.table[j + 1] = b.table[j] + BlendDisplacement(b, double(j) / kBlendNodes, double(j + 1) / kBlendNodes);
  }
  return b;
}

Piece MakeLine(const Eigen::Vector2d& start, double heading, double length, double s0) {
  Piece l;
  l.s0 = s0;
  l.start = start;
  l.heading0 = heading;
  l.length = l.full_length = length;
  return l;
}

struct PathPoint {
  Eigen::Vector2d p, tangent;
  double kappa, heading;
};

PathPoint EvalPiece(const Piece& pc, double sigma) {
  sigma = std::clamp(sigma, 0.0, pc.length);
  PathPoint out;
  if (pc.table.empty()) {
    out.heading = pc.heading0;
    out.tangent = Heading(pc.heading0);
    out.p = pc.start + sigma * out.tangent;
    out.kappa = 0.0;
    return out;
  }
  const double x = sigma / pc.full_length;
  const int j = std::clamp(static_cast<int>(std::floor(x * kBlendNodes)), 0, kBlendNodes - 1);
  out.p = pc.table[j] + BlendDisplacement(pc, double(j) / kBlendNodes, x);
  const Ease e = TurnEase(x, kBlendRamp);
  out.heading = pc.heading0 + pc.turn * e.h;
  out.tangent = Heading(out.heading);
  out.kappa = pc.turn * e.dh / pc.full_length;
  return out;
}

// The unit blend of a turn (full length 1): how far before (and after) the corner it starts
// (ends), and how far its middle passes from the corner.
struct BlendShape {
  double cut, apex;
};
BlendShape UnitBlend(double turn) {
  const double a = std::abs(turn);
  const Piece b = MakeBlend(Eigen::Vector2d::Zero(), 0.0, a, 1.0, 0.0);
  const Eigen::Vector2d end = b.table.back();
  const double cut = end.y() / std::sin(a);
  return {cut, (EvalPiece(b, 0.5).p - Eigen::Vector2d(cut, 0.0)).norm()};
}

// The walls of a scene as they stand, in plan: for clearance (footprints minus door openings)
// and for aiming (faces minus every opening, of walls fully built).
struct PlanWall {
  Eigen::Vector2d a, dir, n;
  double length, half_t;
  std::vector<std::pair<double, double>> solid_doors, solid_all;
  bool target;
};

std::vector<std::pair<double, double>> SolidParts(const bim::Wall& w, bool doors_only) {
  std::vector<std::pair<double, double>> solid = {{0.0, w.length()}};
  for (const bim::Opening& o : w.openings) {
    if (doors_only && o.kind != bim::OpeningKind::kDoor) continue;
    std::vector<std::pair<double, double>> next;
    for (const auto& [a, b] : solid) {
      if (o.offset > a) next.emplace_back(a, std::min(b, o.offset));
      if (o.offset + o.width < b) next.emplace_back(std::max(a, o.offset + o.width), b);
    }
    solid = next;
  }
  return solid;
}

struct SceneGeometry {
  std::vector<PlanWall> walls;
  std::vector<Eigen::Vector2d> doors;

  bool empty() const { return walls.empty(); }

  double Clearance(const Eigen::Vector2d& p) const {
    double best = std::numeric_limits<double>::infinity();
    for (const PlanWall& w : walls) {
      const Eigen::Vector2d rel = p - w.a;
      const double across = std::max(0.0, std::abs(rel.dot(w.n)) - w.half_t);
      const double u = rel.dot(w.dir);
      for (const auto& [a, b] : w.solid_doors) best = std::min(best, std::hypot(std::max({0.0, a - u, u - b}), across));
    }
    return best;
  }

  // The first wall face a horizontal ray meets (openings let it through): distance, wall
  // index and the face's outward normal; distance infinite for none.
  double Cast(const Eigen::Vector2d& p, const Eigen::Vector2d& dir, int* wall, Eigen::Vector2d* normal) const {
    double best = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < walls.size(); ++i) {
      const PlanWall& w = walls[i];
      for (const double side : {1.0, -1.0}) {
        const Eigen::Vector2d n = side * w.n;
        const double dn = dir.dot(n);
        if (dn > -1e-9) continue;  // only faces turned towards the ray
        const Eigen::Vector2d a = w.a + w.half_t * n;
        const double t = (a - p).dot(n) / dn;
        if (!(t > 1e-6) || t >= best) continue;
        const double u = (p + t * dir - a).dot(w.dir);
        for (const auto& [lo, hi] : w.solid_all) {
          if (u >= lo && u <= hi) {
            best = t;
            *wall = static_cast<int>(i);
            *normal = n;
          }
        }
      }
    }
    return best;
  }
};

SceneGeometry GeometryOf(const scenes::Scene* scene) {
  SceneGeometry g;
  if (!scene) return g;
  for (size_t i = 0; i < scene->plan.walls.size(); ++i) {
    const bim::Wall& planned = scene->plan.walls[i];
    bim::Wall w = planned;
    bool target = true;
    if (i < scene->walls.size()) {
      const scenes::WallBuild& b = scene->walls[i];
      if (b.state == scenes::WallBuild::State::kMissing) continue;
      if (b.offset_m != 0.0 || b.angle_rad != 0.0) w = bim::Moved(planned, b.offset_m, b.angle_rad);
      target = b.state != scenes::WallBuild::State::kPartial && !b.studs_only && b.built_length_fraction >= 1.0 &&
               b.built_height_fraction >= 1.0;
    }
    if (w.length() < 1e-6) continue;
    PlanWall p;
    p.a = w.start.head<2>();
    p.dir = w.direction().head<2>().normalized();
    p.n = w.normal.head<2>().normalized();
    p.length = w.length();
    p.half_t = 0.5 * w.thickness;
    p.solid_doors = SolidParts(w, true);
    p.solid_all = SolidParts(w, false);
    p.target = target;
    g.walls.push_back(p);
    for (const bim::Opening& o : planned.openings) {
      if (o.kind == bim::OpeningKind::kDoor) {
        g.doors.push_back((planned.start + (o.offset + 0.5 * o.width) * planned.direction()).head<2>());
      }
    }
  }
  return g;
}

double DistanceToSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d d = b - a;
  const double u = std::clamp((p - a).dot(d) / std::max(d.squaredNorm(), 1e-18), 0.0, 1.0);
  return (p - a - u * d).norm();
}

}  // namespace

struct TrajectoryBuilder {
  using Knot = Trajectory::Knot;
  using Look = Trajectory::Look;

  struct GeoStop {
    double s, heading_in, turn;
  };
  struct Geometry {
    std::vector<Piece> pieces;
    std::vector<double> factor;  // cruise speed factor of each piece
    std::vector<GeoStop> stops;  // the start, every stop, the end
    double length = 0.0;
    bool complete = true;  // reached the requested cut length
  };

  // The path through the points: straights, corner blends and stops. cut_length > 0 ends it
  // exactly there (complete = false when the points are not long enough).
  static Geometry BuildGeometry(const std::vector<Eigen::Vector2d>& points, const WalkOptions& o,
                                const SceneGeometry& scene, double cut_length) {
    // A cut inside a blend, or too soon after one for the walk to come to rest at a walking
    // pace, makes that corner a stop.
    std::set<size_t> stops;
    for (;;) {
      int late_corner = -1;
      Geometry g = BuildGeometry(points, o, scene, cut_length, stops, &late_corner);
      if (late_corner < 0) return g;
      stops.insert(static_cast<size_t>(late_corner));
    }
  }

  static Geometry BuildGeometry(const std::vector<Eigen::Vector2d>& points, const WalkOptions& o,
                                const SceneGeometry& scene, double cut_length, const std::set<size_t>& forced,
                                int* late_corner) {
    std::vector<Eigen::Vector2d> q;
    for (size_t i = 0; i < points.size(); ++i) {
      if (!q.empty() && (points[i] - q.back()).norm() <= 1e-6) continue;
      if (q.size() >= 2) {
        const Eigen::Vector2d d1 = q.back() - q[q.size() - 2], d2 = points[i] - q.back();
        const double turn = WrapAngle(std::atan2(d2.y(), d2.x()) - std::atan2(d1.y(), d1.x()));
        if (std::abs(turn) < 1e-9) q.pop_back();  // straight on: the point is on the way
      }
      q.push_back(points[i]);
    }
    const size_t m = q.size();
    std::vector<double> len(m - 1), h(m - 1);
    for (size_t i = 0; i + 1 < m; ++i) {
      const Eigen::Vector2d d = q[i + 1] - q[i];
      len[i] = d.norm();
      h[i] = std::atan2(d.y(), d.x());
    }
    // Corners: blend cut distance (0: a stop) and the blend's full length.
    std::vector<double> turn(m, 0.0), cut(m, 0.0), full(m, 0.0);
    for (size_t i = 1; i + 1 < m; ++i) {
      turn[i] = WrapAngle(h[i] - h[i - 1]);
      if (std::abs(turn[i]) > kSharpTurn || forced.count(i)) continue;
      const BlendShape shape = UnitBlend(turn[i]);
      double D = std::min({o.corner_cut_m, 0.45 * len[i - 1], 0.45 * len[i]});
      for (const Eigen::Vector2d& c : scene.doors) {
        const double r = (c - q[i]).norm();
        if (r <= 0.01) {
          D = std::min(D, 0.02 / std::max(shape.apex, 1e-9));  // a door at the corner: pass within 2 cm
        } else if (DistanceToSegment(c, q[i - 1], q[i]) < 0.02 || DistanceToSegment(c, q[i], q[i + 1]) < 0.02) {
          D = std::min(D, r - 0.05);  // a door on a straight: the blend starts after it
        }
      }
      for (; D >= kMinCut; D *= 0.75) {
        const double length = D / shape.cut;
        if (o.peak_turn_rate * length / (kBlendPeak * std::abs(turn[i])) < kMinBlendSpeed) break;
        if (!scene.empty()) {
          const Piece b = MakeBlend(q[i] - D * Heading(h[i - 1]), h[i - 1], turn[i], length, 0.0);
          bool clear = true;
          for (int k = 0; k <= 24 && clear; ++k)
            clear = scene.Clearance(EvalPiece(b, length * k / 24.0).p) >= kClearance;
          if (!clear) continue;
        }
        cut[i] = D;
        full[i] = length;
        break;
      }
    }
    Geometry g;
    Rng rng(o.seed * 0x9E3779B97F4A7C15ull + 1);
    double s = 0.0, H = h[0];
    Eigen::Vector2d pos = q[0];
    g.stops.push_back({0.0, H, 0.0});
    bool done = false;
    const auto add = [&](Piece piece, double factor) {
      if (cut_length > 0.0 && s + piece.length >= cut_length) {
        piece.length = cut_length - s;
        done = true;
      }
      if (piece.length > 1e-12) {
        g.pieces.push_back(piece);
        g.factor.push_back(factor);
      }
    };
    for (size_t i = 0; i + 1 < m && !done; ++i) {
      const double lambda = std::max(0.0, len[i] - cut[i] - cut[i + 1]);
      add(MakeLine(pos, H, lambda, s), UniformReal(rng, 0.85, 1.15));
      if (done) {
        if (i > 0 && cut[i] > 0.0 && cut_length - s < kEndRoom) *late_corner = static_cast<int>(i);
        break;
      }
      pos += lambda * Heading(H);
      s += lambda;
      if (i + 2 < m) {
        if (cut[i + 1] == 0.0) {
          g.stops.push_back({s, H, turn[i + 1]});
        } else {
          const Piece b = MakeBlend(pos, H, turn[i + 1], full[i + 1], s);
          add(b, 1.0);
          if (done) {
            *late_corner = static_cast<int>(i + 1);
            break;
          }
          pos = b.table.back();
          s += b.full_length;
        }
        H += turn[i + 1];
      }
    }
    if (done) s = cut_length;
    g.complete = cut_length <= 0.0 || done;
    g.length = s;
    g.stops.push_back({s, g.pieces.empty() ? H : EvalPiece(g.pieces.back(), g.pieces.back().length).heading, 0.0});
    return g;
  }

  // Pauses on long stretches: a stop in the middle of the straight nearest the middle of every
  // run longer than kMaxRun.
  static void SplitLongRuns(Geometry& g) {
    for (bool changed = true; changed;) {
      changed = false;
      for (size_t k = 0; k + 1 < g.stops.size() && !changed; ++k) {
        const double a = g.stops[k].s, b = g.stops[k + 1].s;
        if (b - a <= kMaxRun) continue;
        int best = -1;
        for (size_t j = 0; j < g.pieces.size(); ++j) {
          const Piece& p = g.pieces[j];
          if (!p.table.empty() || p.length < 2.0 || p.s0 < a - 1e-9 || p.s0 + p.length > b + 1e-9) continue;
          const double mid = p.s0 + 0.5 * p.length;
          if (best < 0 || std::abs(mid - 0.5 * (a + b)) <
                              std::abs(g.pieces[best].s0 + 0.5 * g.pieces[best].length - 0.5 * (a + b))) {
            best = static_cast<int>(j);
          }
        }
        if (best < 0) continue;
        Piece first = g.pieces[best];
        first.length = first.full_length = 0.5 * g.pieces[best].length;
        Piece second = MakeLine(first.start + first.length * Heading(first.heading0), first.heading0,
                                g.pieces[best].length - first.length, first.s0 + first.length);
        g.pieces[best] = first;
        g.pieces.insert(g.pieces.begin() + best + 1, second);
        g.factor.insert(g.factor.begin() + best + 1, g.factor[best]);
        g.stops.insert(g.stops.begin() + k + 1, GeoStop{second.s0, first.heading0, 0.0});
        changed = true;
      }
    }
  }

  static double BlendSpeed(const Piece& p, const WalkOptions& o) {
    return o.peak_turn_rate * p.full_length / (kBlendPeak * std::abs(p.turn));
  }

  // The speed profile of the run from rest at arc length a to rest at b, at cruise speed
  // `cruise`: knots (t from the run's start, s, v).
  static std::vector<Knot> PlanRun(const Geometry& g, double a, double b, double cruise, const WalkOptions& o) {
    struct Zone {
      bool constant;
      double s0, s1, cap;
    };
    std::vector<Zone> zones;
    const double top_cruise = std::max(cruise, kHandheldSpeed);
    for (size_t j = 0; j < g.pieces.size(); ++j) {
      const Piece& p = g.pieces[j];
      if (p.s0 < a - 1e-9 || p.s0 >= b - 1e-9) continue;
      const bool blend = !p.table.empty();
      const bool constant = blend && p.length == p.full_length;
      const double cap = blend ? std::min(BlendSpeed(p, o), cruise) : std::min(cruise * g.factor[j], top_cruise);
      if (!constant && !zones.empty() && !zones.back().constant) {
        zones.back().s1 = p.s0 + p.length;
        zones.back().cap = std::min(zones.back().cap, cap);
        continue;
      }
      if (constant && (zones.empty() || zones.back().constant)) {
        zones.push_back({false, p.s0, p.s0, std::numeric_limits<double>::infinity()});
      }
      zones.push_back({constant, p.s0, p.s0 + p.length, cap});
    }
    if (zones.empty()) return {{0.0, a, 0.0}};
    if (zones.back().constant) zones.push_back({false, b, b, std::numeric_limits<double>::infinity()});
    zones.front().s0 = a;
    zones.back().s1 = b;
    // Constant zones (blends): no faster than the straights around them, and reachable from
    // rest at both ends at the ramps' acceleration.
    for (size_t j = 1; j + 1 < zones.size(); j += 2) {
      zones[j].cap = std::min({zones[j].cap, zones[j - 1].cap, zones[j + 1].cap});
    }
    // Reachable at the ramps' acceleration, with every ramp lasting at least kMinRamp (a
    // bounded jerk): blends too close together for a ramp between them share a speed.
    const auto ramp = [](double v0, double v1) {
      return v0 == v1 ? 0.0 : std::max(std::abs(v1 * v1 - v0 * v0) / kRampK, 0.5 * kMinRamp * (v0 + v1));
    };
    const auto from_rest = [](double lambda) { return std::min(std::sqrt(kRampK * lambda), 2.0 * lambda / kMinRamp); };
    const size_t last = zones.size() - 1;
    for (int iteration = 0; iteration < 100; ++iteration) {
      bool changed = false;
      double prev = 0.0;
      for (size_t j = 1; j < last; j += 2) {
        const double lambda = zones[j - 1].s1 - zones[j - 1].s0;
        const double reach = j == 1 ? from_rest(lambda) : std::sqrt(prev * prev + kRampK * lambda);
        if (reach < zones[j].cap) zones[j].cap = reach, changed = true;
        prev = zones[j].cap;
      }
      double next = 0.0;
      for (std::ptrdiff_t j = static_cast<std::ptrdiff_t>(last) - 1; j >= 1; j -= 2) {
        const double lambda = zones[j + 1].s1 - zones[j + 1].s0;
        const double reach =
            j + 1 == static_cast<std::ptrdiff_t>(last) ? from_rest(lambda) : std::sqrt(next * next + kRampK * lambda);
        if (reach < zones[j].cap) zones[j].cap = reach, changed = true;
        next = zones[j].cap;
      }
      for (size_t j = 2; j < last; j += 2) {
        double& a_cap = zones[j - 1].cap;
        double& b_cap = zones[j + 1].cap;
        if (ramp(a_cap, b_cap) > zones[j].s1 - zones[j].s0) {
          a_cap = b_cap = std::min(a_cap, b_cap);
          changed = true;
        }
      }
      if (!changed) break;
    }
    std::vector<Knot> knots = {{0.0, a, 0.0}};
    const auto push = [&](double s, double v) {
      if (s <= knots.back().s + 1e-9) return;
      const Knot& k = knots.back();
      knots.push_back({k.t + 2.0 * (s - k.s) / (k.v + v), s, v});
    };
    for (size_t j = 0; j < zones.size(); j += 2) {
      const double v_in = j == 0 ? 0.0 : zones[j - 1].cap, v_out = j + 1 < zones.size() ? zones[j + 1].cap : 0.0;
      const double lambda = zones[j].s1 - zones[j].s0;
      const auto fits = [&](double top) { return ramp(v_in, top) + ramp(v_out, top) <= lambda; };
      double top = std::max(v_in, v_out);
      if (fits(zones[j].cap) && zones[j].cap > top) {
        top = zones[j].cap;
      } else if (top == 0.0) {  // a short run: as fast as the ramps allow
        top = std::min(zones[j].cap, from_rest(0.5 * lambda));
      } else {
        double lo = top, hi = std::max(top, zones[j].cap);
        for (int i = 0; i < 50; ++i) {
          const double mid = 0.5 * (lo + hi);
          (fits(mid) ? lo : hi) = mid;
        }
        top = lo;
      }
      double r_in = ramp(v_in, top), r_out = ramp(v_out, top);
      if (r_in + r_out > lambda) {  // rounding only
        const double scale = lambda / std::max(r_in + r_out, 1e-300);
        r_in *= scale;
        r_out *= scale;
      }
      push(zones[j].s0 + r_in, top);
      push(zones[j].s1 - r_out, top);
      push(zones[j].s1, v_out);
      if (j + 1 < zones.size()) push(zones[j + 1].s1, zones[j + 1].cap);
    }
    return knots;
  }

  static double RunTime(const Geometry& g, size_t k, double cruise, const WalkOptions& o) {
    return PlanRun(g, g.stops[k].s, g.stops[k + 1].s, cruise, o).back().t;
  }
  static double MovingTime(const Geometry& g, double cruise, const WalkOptions& o) {
    double t = 0.0;
    for (size_t k = 0; k + 1 < g.stops.size(); ++k) t += RunTime(g, k, cruise, o);
    return t;
  }
  static double TurnDuration(const GeoStop& s, const WalkOptions& o) {
    return std::abs(s.turn) > 1e-9 ? TurnSeconds(s.turn, o.peak_turn_rate) : 0.0;
  }
  static double TurnTime(const Geometry& g, const WalkOptions& o) {
    double t = 0.0;
    for (const GeoStop& s : g.stops) t += TurnDuration(s, o);
    return t;
  }

  // Stops (turn, then pause) and runs in time.
  static void Assemble(Trajectory& tr, const Geometry& g, double cruise, const std::vector<double>& pauses) {
    const WalkOptions& o = tr.options_;
    tr.pieces_ = g.pieces;
    tr.knots_ = {{0.0, 0.0, 0.0}};
    tr.stops_.clear();
    double t = 0.0;
    for (size_t k = 0; k < g.stops.size(); ++k) {
      const GeoStop& gs = g.stops[k];
      const double turn_duration = TurnDuration(gs, o), duration = turn_duration + pauses[k];
      if (duration > 0.0) {
        tr.stops_.push_back({t, turn_duration, duration, gs.heading_in, gs.turn});
        t += duration;
        tr.knots_.push_back({t, gs.s, 0.0});
      }
      if (k + 1 == g.stops.size()) break;
      const std::vector<Knot> run = PlanRun(g, gs.s, g.stops[k + 1].s, cruise, o);
      for (size_t j = 1; j < run.size(); ++j) tr.knots_.push_back({t + run[j].t, run[j].s, run[j].v});
      t += run.back().t;
    }
    if (tr.knots_.size() < 2) tr.knots_.push_back({t, g.length, 0.0});
    tr.end_s_ = t;
  }

  struct Base {
    Eigen::Vector2d p, vel, acc;
    double speed, dspeed, ddspeed, s, yaw, yaw_rate;
  };

  static Base BaseAt(const Trajectory& tr, double t) {
    Base b;
    const auto& knots = tr.knots_;
    const auto kit = std::upper_bound(knots.begin(), knots.end(), t, [](double v, const Knot& k) { return v < k.t; });
    const std::ptrdiff_t found = kit - knots.begin() - 1;
    const size_t k = std::min(static_cast<size_t>(std::max<std::ptrdiff_t>(found, 0)), knots.size() - 2);
    const Knot &k0 = knots[k], &k1 = knots[k + 1];
    const double dt = k1.t - k0.t, x = std::clamp((t - k0.t) / dt, 0.0, 1.0), dv = k1.v - k0.v;
    const Ease e = QuinticEase(x);
    b.speed = k0.v + dv * e.h;
    b.dspeed = dv * e.dh / dt;
    b.ddspeed = dv * e.ddh / (dt * dt);
    b.s = k0.s + dt * (k0.v * x + dv * QuinticEaseIntegral(x));
    const auto& pieces = tr.pieces_;
    // The piece of this knot interval's run: at a run's end (a corner with a stop) the piece
    // arriving there, not the one leaving.
    const double s_lookup = k1.s > k0.s ? std::clamp(b.s, k0.s, k1.s) : b.s;
    const auto pit =
        std::upper_bound(pieces.begin(), pieces.end(), s_lookup, [](double v, const Piece& p) { return v < p.s0; });
    std::ptrdiff_t j = std::max<std::ptrdiff_t>(pit - pieces.begin() - 1, 0);
    if (k1.s > k0.s && j > 0 && pieces[j].s0 >= k1.s) --j;
    const Piece& piece = pieces[j];
    const PathPoint pp = EvalPiece(piece, b.s - piece.s0);
    const Eigen::Vector2d normal(-pp.tangent.y(), pp.tangent.x());
    b.p = pp.p;
    b.vel = b.speed * pp.tangent;
    b.acc = pp.kappa * b.speed * b.speed * normal + b.dspeed * pp.tangent;
    b.yaw = pp.heading;
    b.yaw_rate = pp.kappa * b.speed;
    const auto& stops = tr.stops_;
    const auto sit =
        std::upper_bound(stops.begin(), stops.end(), t, [](double v, const Trajectory::Stop& s) { return v < s.t0; });
    if (sit != stops.begin()) {
      const Trajectory::Stop& st = *std::prev(sit);
      if (t <= st.t0 + st.duration) {
        b.yaw = st.yaw0;
        b.yaw_rate = 0.0;
        if (st.turn_duration > 0.0) {
          const Ease turn = TurnEase((t - st.t0) / st.turn_duration, TurnRampFraction(st.turn_duration));
          b.yaw += st.turn * turn.h;
          b.yaw_rate = st.turn * turn.dh / st.turn_duration;
        }
      }
    }
    return b;
  }

  static double LookWeight(const Look& l, double t, double* dw) {
    const double u = t - l.t0;
    *dw = 0.0;
    if (u <= 0.0 || u >= 2.0 * l.rise + l.hold) return 0.0;
    if (u < l.rise) {
      const Ease e = TurnEase(u / l.rise, TurnRampFraction(l.rise));
      *dw = e.dh / l.rise;
      return e.h;
    }
    if (u <= l.rise + l.hold) return 1.0;
    const Ease e = TurnEase((u - l.rise - l.hold) / l.rise, TurnRampFraction(l.rise));
    *dw = -e.dh / l.rise;
    return 1.0 - e.h;
  }

  // The yaw a look-around adds to the base yaw, and its rate.
  static void LookYaw(const Look& l, const Base& b, double t, double* yaw, double* yaw_rate) {
    double dw;
    const double w = LookWeight(l, t, &dw);
    double delta = l.offset, ddelta = 0.0;
    if (l.aimed) {
      const Eigen::Vector2d d = l.target - b.p;
      delta = WrapAngle(std::atan2(d.y(), d.x()) - b.yaw);
      ddelta = (-d.x() * b.vel.y() + d.y() * b.vel.x()) / d.squaredNorm() - b.yaw_rate;
    }
    *yaw = w * delta;
    *yaw_rate = dw * delta + w * ddelta;
  }

  static double LookEnd(const Look& l) { return l.t0 + 2.0 * l.rise + l.hold; }

  // Look-arounds now and then: towards a wall seen from where the camera is then (with a
  // scene), else by a fixed angle, alternating sides.
  static void ScheduleLooks(Trajectory& tr, const SceneGeometry& scene) {
    const WalkOptions& o = tr.options_;
    tr.looks_.clear();
    if (!(o.look_amplitude > 0.0)) return;
    Rng rng(o.seed * 0x9E3779B97F4A7C15ull + 2);
    double side = 1.0, last_end = 0.0;
    for (double centre = o.look_period_s * UniformReal(rng, 0.3, 0.7); centre < tr.end_s_;) {
      const Base b = BaseAt(tr, centre);
      const bool standing = b.speed < 0.02;
      const double limit = standing ? std::min(2.6, 2.0 * o.look_amplitude) : o.look_amplitude;
      const double hold = UniformReal(rng, 1.5, 3.0);
      bool accepted = false;
      if (!scene.empty()) {
        struct Candidate {
          double score, alpha;
          Eigen::Vector2d target;
          int wall;
        };
        std::vector<Candidate> candidates;
        const int steps = static_cast<int>(std::ceil(2.0 * limit / 0.05));
        for (int i = 0; i <= steps; ++i) {
          const double alpha = -limit + 2.0 * limit * i / steps;
          if (std::abs(alpha) < std::min(0.35, 0.5 * limit)) continue;
          const Eigen::Vector2d dir = Heading(b.yaw + alpha);
          int wall = -1;
          Eigen::Vector2d n = Eigen::Vector2d::Zero();
          const double d = scene.Cast(b.p, dir, &wall, &n);
          const bool inspect = o.inspect_walls_m > 0.0;
          if (!(d >= (inspect ? 0.4 : 1.0) && d <= (inspect ? o.inspect_walls_m : 5.0)) || !scene.walls[wall].target)
            continue;
          const double incidence = -dir.dot(n);
          if (incidence < 0.5) continue;
          if (!inspect && !StructureInView(scene, b.p, b.yaw + alpha)) continue;
          candidates.push_back(
              {incidence + 0.5 * (alpha * side > 0.0) + 0.3 * UniformUnit(rng), alpha, b.p + d * dir, wall});
        }
        std::sort(candidates.begin(), candidates.end(),
                  [](const Candidate& x, const Candidate& y) { return x.score > y.score; });
        for (size_t c = 0; c < std::min<size_t>(candidates.size(), 4) && !accepted; ++c) {
          const double rise = TurnSeconds(std::abs(candidates[c].alpha) + 0.3, o.peak_turn_rate);
          const Look l{centre - 0.5 * hold - rise, rise, hold, true, candidates[c].target, 0.0};
          if (l.t0 < last_end + 0.3 || LookEnd(l) > tr.end_s_ || !Valid(tr, scene, l, candidates[c].wall)) continue;
          tr.looks_.push_back(l);
          side = candidates[c].alpha > 0.0 ? -1.0 : 1.0;
          accepted = true;
        }
      } else {
        const double offset = side * limit * UniformReal(rng, 0.6, 1.0);
        const double rise = TurnSeconds(offset, o.peak_turn_rate);
        const Look l{centre - 0.5 * hold - rise, rise, hold, false, Eigen::Vector2d::Zero(), offset};
        if (l.t0 >= last_end + 0.3 && LookEnd(l) <= tr.end_s_) {
          tr.looks_.push_back(l);
          side = -side;
          accepted = true;
        }
      }
      if (accepted) {
        last_end = LookEnd(tr.looks_.back());
        centre = std::max(centre + o.look_period_s * UniformReal(rng, 0.6, 1.4), last_end + 3.0);
      } else {
        centre += 1.0;
      }
    }
  }

  // The yaw the look-around under way at t adds, and its rate (zero between look-arounds).
  static void ActiveLookYaw(const Trajectory& tr, const Base& b, double t, double* yaw, double* yaw_rate) {
    *yaw = 0.0;
    *yaw_rate = 0.0;
    const auto lit = std::upper_bound(tr.looks_.begin(), tr.looks_.end(), t,
                                      [](double value, const Look& l) { return value < l.t0; });
    if (lit != tr.looks_.begin()) LookYaw(*std::prev(lit), b, t, yaw, yaw_rate);
  }

  // The yaw of the walk before the gaze seek: the way, the stops' turns and the look-arounds.
  static double YawBeforeGaze(const Trajectory& tr, const Base& b, double t) {
    double dyaw, dyaw_rate;
    ActiveLookYaw(tr, b, t, &dyaw, &dyaw_rate);
    return b.yaw + dyaw;
  }

  // A view one wall fills: the middle of a handheld camera's field (+-0.5 rad) meets one plane
  // (one wall face, or collinear faces of walls split in the plan), at a median distance at
  // which the wall still spans the field from floor to ceiling (3.5 m).
  static bool Blank(const SceneGeometry& scene, const Eigen::Vector2d& p, double yaw) {
    Eigen::Vector2d first_n = Eigen::Vector2d::Zero();
    double first_offset = 0.0;
    std::vector<double> distances;
    for (int k = -5; k <= 5; ++k) {
      int wall = -1;
      Eigen::Vector2d n = Eigen::Vector2d::Zero();
      const Eigen::Vector2d dir = Heading(yaw + 0.1 * k);
      const double d = scene.Cast(p, dir, &wall, &n);
      if (!std::isfinite(d) || wall < 0) return false;
      const double offset = n.dot(p + d * dir);
      if (k == -5) {
        first_n = n;
        first_offset = offset;
      } else if (n.dot(first_n) < std::cos(10.0 * M_PI / 180.0) || std::abs(offset - first_offset) > 0.1) {
        return false;
      }
      distances.push_back(d);
    }
    std::nth_element(distances.begin(), distances.begin() + 5, distances.end());
    return distances[5] < 3.5;
  }

  // The least offset on one side (+1 or -1) within gaze_seek that keeps the view from being
  // blank; gaze_seek itself when none does.
  static double SeekOffset(const SceneGeometry& scene, const Eigen::Vector2d& p, double yaw, double side,
                           double limit) {
    for (double a = 0.1; a < limit + 1e-9; a += 0.1) {
      if (!Blank(scene, p, yaw + side * a)) return a;
    }
    return limit;
  }

  // The gaze seek. On a grid of kGazeStep, the views that would be blank form episodes; for
  // each, the side that needs the lesser turn over the whole episode, and the largest turn the
  // episode needs on that side, held from half a second before it to half a second after (a
  // person looks away before the wall comes close and keeps looking away while passing it).
  // Then smoothed (a Gaussian of 0.4 s) and limited to the peak turn rate, as the control points
  // of a cubic B-spline.
  static void ScheduleGaze(Trajectory& tr, const SceneGeometry& scene) {
    const WalkOptions& o = tr.options_;
    tr.gaze_.clear();
    Rng rng(o.seed * 0x9E3779B97F4A7C15ull + 3);
    // The wander: three sinusoids per axis (0.12-0.2, 0.3-0.5 and 0.7-1.1 Hz) sharing the RMS
    // rate equally, random phases.
    for (auto* axis : {&tr.wander_yaw_, &tr.wander_pitch_}) {
      axis->clear();
      if (!(o.gaze_wander_rate > 0.0)) continue;
      const double bands[3][2] = {{0.12, 0.2}, {0.3, 0.5}, {0.7, 1.1}};
      for (const auto& band : bands) {
        const double omega = 2.0 * M_PI * UniformReal(rng, band[0], band[1]);
        // A sinusoid of rate amplitude r has RMS rate r / sqrt(2); three share rate^2 equally.
        const double rate_amplitude = o.gaze_wander_rate * std::sqrt(2.0 / 3.0);
        axis->push_back({rate_amplitude / omega, omega, UniformReal(rng, 0.0, 2.0 * M_PI)});
      }
    }
    if (scene.empty() || !(o.gaze_seek > 0.0) || o.inspect_walls_m > 0.0) return;
    const int n = static_cast<int>(std::ceil(tr.end_s_ / kGazeStep)) + 1;
    std::vector<Eigen::Vector2d> at(static_cast<size_t>(n));
    std::vector<double> yaw(static_cast<size_t>(n));
    std::vector<bool> blank(static_cast<size_t>(n));
    for (int k = 0; k < n; ++k) {
      const double t = std::min(k * kGazeStep, tr.end_s_);
      const Base b = BaseAt(tr, t);
      at[k] = b.p;
      yaw[k] = YawBeforeGaze(tr, b, t);
      blank[k] = Blank(scene, b.p, yaw[k]);
    }
    std::vector<double> wanted(static_cast<size_t>(n), 0.0);
    const int hold = static_cast<int>(std::lround(0.5 / kGazeStep));
    for (int k = 0; k < n;) {
      if (!blank[k]) {
        ++k;
        continue;
      }
      int end = k;
      while (end < n && blank[end]) ++end;
      double need[2] = {0.0, 0.0}, sum[2] = {0.0, 0.0};
      for (int side = 0; side < 2; ++side) {
        for (int j = k; j < end; ++j) {
          const double a = SeekOffset(scene, at[j], yaw[j], side ? -1.0 : 1.0, o.gaze_seek);
          need[side] = std::max(need[side], a);
          sum[side] += a;
        }
      }
      const int side = sum[1] < sum[0] ? 1 : 0;
      const double offset = (side ? -1.0 : 1.0) * need[side];
      for (int j = std::max(0, k - hold); j < std::min(n, end + hold); ++j) {
        if (std::abs(offset) > std::abs(wanted[j])) wanted[j] = offset;
      }
      k = end;
    }
    // Gaussian smoothing, sigma 0.4 s.
    const double sigma = 0.4;
    const int half = static_cast<int>(std::ceil(3.0 * sigma / kGazeStep));
    std::vector<double> kernel;
    double total = 0.0;
    for (int i = -half; i <= half; ++i) {
      kernel.push_back(std::exp(-0.5 * std::pow(i * kGazeStep / sigma, 2)));
      total += kernel.back();
    }
    std::vector<double> smooth(wanted.size(), 0.0);
    for (int k = 0; k < n; ++k) {
      for (int i = -half; i <= half; ++i) {
        const int j = std::clamp(k + i, 0, n - 1);
        smooth[static_cast<size_t>(k)] +=
            kernel[static_cast<size_t>(i + half)] * wanted[static_cast<size_t>(j)] / total;
      }
    }
    // Rate limit (both ways, so that it stays symmetric in time).
    const double step = o.peak_turn_rate * kGazeStep;
    for (int pass = 0; pass < 2; ++pass) {
      for (int k = 1; k < n; ++k) smooth[k] = std::clamp(smooth[k], smooth[k - 1] - step, smooth[k - 1] + step);
      for (int k = n - 2; k >= 0; --k) smooth[k] = std::clamp(smooth[k], smooth[k + 1] - step, smooth[k + 1] + step);
    }
    if (std::all_of(smooth.begin(), smooth.end(), [](double v) { return std::abs(v) < 1e-12; })) return;
    tr.gaze_ = std::move(smooth);
  }

  // The gaze seek's offset and its rate at t: the uniform cubic B-spline over the control
  // points (C2, so the IMU sees a smooth rate), clamped at both ends.
  static void GazeYaw(const Trajectory& tr, double t, double* yaw, double* yaw_rate) {
    *yaw = 0.0;
    *yaw_rate = 0.0;
    if (tr.gaze_.empty()) return;
    const int n = static_cast<int>(tr.gaze_.size());
    const double x = t / kGazeStep;
    const int i = static_cast<int>(std::floor(x));
    const double u = x - i;
    const auto c = [&](int j) { return tr.gaze_[static_cast<size_t>(std::clamp(j, 0, n - 1))]; };
    const double p0 = c(i - 1), p1 = c(i), p2 = c(i + 1), p3 = c(i + 2);
    const double u2 = u * u, u3 = u2 * u;
    *yaw = ((1 - u) * (1 - u) * (1 - u) * p0 + (3 * u3 - 6 * u2 + 4) * p1 + (-3 * u3 + 3 * u2 + 3 * u + 1) * p2 +
            u3 * p3) /
           6.0;
    *yaw_rate =
        (-(1 - u) * (1 - u) * p0 + (3 * u2 - 4 * u) * p1 + (-3 * u2 + 2 * u + 1) * p2 + u2 * p3) / (2.0 * kGazeStep);
  }

  static void WanderAt(const std::vector<Trajectory::Wander>& axis, double t, double* angle, double* rate) {
    *angle = 0.0;
    *rate = 0.0;
    for (const Trajectory::Wander& w : axis) {
      *angle += w.amplitude * std::sin(w.omega * t + w.phase);
      *rate += w.amplitude * w.omega * std::cos(w.omega * t + w.phase);
    }
  }

  // People look at things (a corner, a door, the next room), not at the middle of a blank wall
  // filling the view: a look-around's view, the middle +-0.4 rad of a handheld camera's field,
  // must take in two walls at an angle (a corner) or a range step of a metre (a door, an
  // opening, a wall's end). A view of one plane alone leaves any visual or depth tracker three
  // degrees of freedom it cannot see, which no operator who wants a map does for seconds.
  static bool StructureInView(const SceneGeometry& scene, const Eigen::Vector2d& p, double yaw) {
    std::vector<Eigen::Vector2d> normals;
    double near = std::numeric_limits<double>::infinity(), far = 0.0;
    for (int k = -4; k <= 4; ++k) {
      int wall = -1;
      Eigen::Vector2d n = Eigen::Vector2d::Zero();
      const double d = scene.Cast(p, Heading(yaw + 0.1 * k), &wall, &n);
      if (!std::isfinite(d) || wall < 0) return true;  // the view reaches beyond the scene's walls
      near = std::min(near, d);
      far = std::max(far, d);
      for (const Eigen::Vector2d& m : normals) {
        if (std::abs(m.dot(n)) < std::cos(30.0 * M_PI / 180.0)) return true;
      }
      normals.push_back(n);
    }
    return far - near > 1.0 + 0.2 * near;  // beyond what a plane seen obliquely spans
  }

  // A look-around at a wall point is kept when the turn stays moderate and continuous, and the
  // point stays in sight (the first wall along the ray) while the gaze holds on it.
  static bool Valid(const Trajectory& tr, const SceneGeometry& scene, const Look& l, int wall) {
    const double rate = tr.options_.peak_turn_rate;
    double previous = 0.0;
    const int n = static_cast<int>(std::ceil((LookEnd(l) - l.t0) / 0.05));
    for (int i = 0; i <= n; ++i) {
      const double t = l.t0 + (LookEnd(l) - l.t0) * i / n;
      const Base b = BaseAt(tr, t);
      const Eigen::Vector2d d = l.target - b.p;
      if (d.norm() < (tr.options_.inspect_walls_m > 0.0 ? 0.3 : 0.7)) return false;
      const double delta = WrapAngle(std::atan2(d.y(), d.x()) - b.yaw);
      if (std::abs(delta) > 2.8 || (i > 0 && std::abs(delta - previous) > 0.3)) return false;
      previous = delta;
      double yaw, yaw_rate;
      LookYaw(l, b, t, &yaw, &yaw_rate);
      // The camera as a whole (the way's turn and the look's) turns no faster than the rate.
      if (std::abs(b.yaw_rate + yaw_rate) > rate) return false;
      if (t >= l.t0 + l.rise && t <= l.t0 + l.rise + l.hold) {
        int hit = -1;
        Eigen::Vector2d normal = Eigen::Vector2d::Zero();
        const double reach = scene.Cast(b.p, d.normalized(), &hit, &normal);
        if (hit != wall || std::abs(reach - d.norm()) > 0.05) return false;
      }
    }
    return true;
  }
};

std::vector<std::string> WalkOptions::Validate() const {
  std::vector<std::string> problems;
  if (!(peak_speed > 0.0 && peak_speed <= 3.0)) problems.push_back("peak_speed must be in (0, 3] m/s");
  if (!(peak_turn_rate > 0.0 && peak_turn_rate <= 6.0)) problems.push_back("peak_turn_rate must be in (0, 6] rad/s");
  if (!(eye_height > 0.2 && eye_height < 3.0)) problems.push_back("eye_height must be in (0.2, 3) m");
  if (!(step_frequency > 0.0) || !(look_period_s > 0.0)) problems.push_back("frequencies must be positive");
  if (!(std::abs(gaze_pitch) < 1.2)) problems.push_back("gaze_pitch must be within +-1.2 rad");
  if (!(look_amplitude >= 0.0 && look_amplitude <= 2.6)) problems.push_back("look_amplitude must be in [0, 2.6] rad");
  if (!(pause_s >= 0.0 && pause_s <= 600.0)) problems.push_back("pause_s must be in [0, 600] s");
  if (!(corner_cut_m >= 0.0 && corner_cut_m <= 5.0)) problems.push_back("corner_cut_m must be in [0, 5] m");
  if (!(gaze_seek >= 0.0 && gaze_seek <= 1.6)) problems.push_back("gaze_seek must be in [0, 1.6] rad");
  if (!(gaze_wander_rate >= 0.0 && gaze_wander_rate <= 1.0))
    problems.push_back("gaze_wander_rate must be in [0, 1] rad/s");
  if (!(inspect_walls_m >= 0.0 && inspect_walls_m <= 5.0)) problems.push_back("inspect_walls_m must be in [0, 5] m");
  if (!(std::abs(bob_amplitude) <= 0.1) || !(std::abs(sway_amplitude) <= 0.3)) {
    problems.push_back("bob_amplitude must be within 0.1 m and sway_amplitude within 0.3 rad");
  }
  return problems;
}

namespace {

std::vector<Eigen::Vector2d> Distinct(const std::vector<Eigen::Vector3d>& floor_points) {
  std::vector<Eigen::Vector2d> points;
  for (const Eigen::Vector3d& p : floor_points) {
    if (points.empty() || (p.head<2>() - points.back()).norm() > 1e-6) points.push_back(p.head<2>());
  }
  if (points.size() < 2) throw InputError("walk", "a walk needs at least two distinct points");
  return points;
}

}  // namespace

Trajectory Trajectory::Walk(const std::vector<Eigen::Vector3d>& floor_points, const WalkOptions& options,
                            std::int64_t start_ns, double max_duration_s, const scenes::Scene* scene) {
  const auto problems = options.Validate();
  if (!problems.empty()) throw InputError("walk", problems.front());
  const std::vector<Eigen::Vector2d> points = Distinct(floor_points);
  const SceneGeometry geometry = GeometryOf(scene);
  TrajectoryBuilder::Geometry g = TrajectoryBuilder::BuildGeometry(points, options, geometry, 0.0);
  TrajectoryBuilder::SplitLongRuns(g);
  Trajectory t;
  t.options_ = options;
  t.start_ns_ = start_ns;
  t.z_ = floor_points.front().z() + options.eye_height;
  TrajectoryBuilder::Assemble(t, g, options.peak_speed, std::vector<double>(g.stops.size(), options.pause_s));
  if (max_duration_s > 0.0) t.end_s_ = std::min(t.end_s_, max_duration_s);
  TrajectoryBuilder::ScheduleLooks(t, geometry);
  TrajectoryBuilder::ScheduleGaze(t, geometry);
  return t;
}

Trajectory Trajectory::WalkFor(const std::vector<Eigen::Vector3d>& floor_points, const WalkOptions& options,
                               double path_length_m, double duration_s, std::int64_t start_ns,
                               const scenes::Scene* scene) {
  const auto problems = options.Validate();
  if (!problems.empty()) throw InputError("walk", problems.front());
  if (!(path_length_m > 0.0) || !(duration_s > 0.0)) {
    throw InputError("walk", "path length and duration must be positive");
  }
  // The tour there and back, repeated until the rounded path is long enough, cut to the exact
  // length.
  std::vector<Eigen::Vector2d> tour = Distinct(floor_points);
  for (size_t i = tour.size() - 1; i-- > 0;) tour.push_back(tour[i]);
  const SceneGeometry geometry = GeometryOf(scene);
  std::vector<Eigen::Vector2d> points = {tour[0]};
  double polyline = 0.0;
  size_t next = 1;
  TrajectoryBuilder::Geometry g;
  for (double wanted = 1.3 * path_length_m + 2.0;; wanted *= 1.5) {
    for (; polyline < wanted; next = next % (tour.size() - 1) + 1) {
      polyline += (tour[next] - points.back()).norm();
      points.push_back(tour[next]);
    }
    g = TrajectoryBuilder::BuildGeometry(points, options, geometry, path_length_m);
    if (g.complete) break;
  }
  TrajectoryBuilder::SplitLongRuns(g);
  const double turn_time = TrajectoryBuilder::TurnTime(g, options);
  const auto moving = [&](double cruise) { return TrajectoryBuilder::MovingTime(g, cruise, options); };
  const double available = duration_s - turn_time;
  if (available <= 0.0 || moving(kHandheldSpeed) > available) {
    char text[200];
    std::snprintf(text, sizeof(text),
                  "walking %g m in %g s needs more than a handheld walk's 0.6 m/s: its turns alone take %.1f s "
                  "at peak_turn_rate %g rad/s",
                  path_length_m, duration_s, turn_time, options.peak_turn_rate);
    throw InputError("walk", text);
  }
  // The cruise speed that leaves about kPauseFraction of the time for pauses.
  const double target = (1.0 - kPauseFraction) * duration_s - turn_time;
  double cruise = kMinCruise;
  if (moving(kMinCruise) > target) {
    double lo = kMinCruise, hi = kHandheldSpeed;
    if (moving(hi) >= target) {
      cruise = hi;
    } else {
      for (int i = 0; i < 60; ++i) {
        const double mid = 0.5 * (lo + hi);
        (moving(mid) > target ? lo : hi) = mid;
      }
      cruise = hi;
    }
  }
  const double spare = std::max(0.0, available - moving(cruise));
  Trajectory t;
  t.options_ = options;
  t.start_ns_ = start_ns;
  t.z_ = floor_points.front().z() + options.eye_height;
  TrajectoryBuilder::Assemble(t, g, cruise, std::vector<double>(g.stops.size(), spare / g.stops.size()));
  t.end_s_ = duration_s;
  TrajectoryBuilder::ScheduleLooks(t, geometry);
  TrajectoryBuilder::ScheduleGaze(t, geometry);
  return t;
}

std::int64_t Trajectory::end_ns() const { return start_ns_ + static_cast<std::int64_t>(std::floor(end_s_ * 1e9)); }

double Trajectory::PathLength() const { return TrajectoryBuilder::BaseAt(*this, end_s_).s; }

MotionState Trajectory::StateAt(std::int64_t t_ns) const {
  const double t = std::clamp(static_cast<double>(t_ns - start_ns_) * 1e-9, 0.0, end_s_);
  const TrajectoryBuilder::Base b = TrajectoryBuilder::BaseAt(*this, t);
  Eigen::Vector3d p(b.p.x(), b.p.y(), z_), v(b.vel.x(), b.vel.y(), 0.0), a(b.acc.x(), b.acc.y(), 0.0);
  double yaw = b.yaw, yaw_rate = b.yaw_rate;
  {
    double dyaw, dyaw_rate;
    TrajectoryBuilder::ActiveLookYaw(*this, b, t, &dyaw, &dyaw_rate);
    yaw += dyaw;
    yaw_rate += dyaw_rate;
  }
  {
    double gaze, gaze_rate, wander, wander_rate;
    TrajectoryBuilder::GazeYaw(*this, t, &gaze, &gaze_rate);
    TrajectoryBuilder::WanderAt(wander_yaw_, t, &wander, &wander_rate);
    yaw += gaze + wander;
    yaw_rate += gaze_rate + wander_rate;
  }
  const WalkOptions& o = options_;
  // Head bob and sway grow with the speed (g = v / kRefSpeed), so they vanish at rest.
  const double g = b.speed / kRefSpeed, dg = b.dspeed / kRefSpeed, ddg = b.ddspeed / kRefSpeed;
  const double w = 2.0 * M_PI * o.step_frequency;
  const double osc = std::sin(w * t), dosc = w * std::cos(w * t), ddosc = -w * w * osc;
  p.z() += o.bob_amplitude * g * osc;
  v.z() += o.bob_amplitude * (dg * osc + g * dosc);
  a.z() += o.bob_amplitude * (ddg * osc + 2.0 * dg * dosc + g * ddosc);
  const double ws = 0.5 * w;
  const double roll = o.sway_amplitude * g * std::sin(ws * t);
  const double roll_rate = o.sway_amplitude * (dg * std::sin(ws * t) + g * ws * std::cos(ws * t));
  // The hand's wander around the lowered pitch.
  double pitch_wander, pitch_rate;
  TrajectoryBuilder::WanderAt(wander_pitch_, t, &pitch_wander, &pitch_rate);
  const double pitch = o.gaze_pitch + pitch_wander;

  // R_w_b = Rz(yaw) Ry(pitch) Rx(roll); pitch > 0 lowers the gaze (x forward turns to -z).
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d Ry = Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d Rx = Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d R_w_b = Rz * Ry * Rx;
  const Eigen::Vector3d omega_w = yaw_rate * Eigen::Vector3d::UnitZ() + pitch_rate * (Rz * Eigen::Vector3d::UnitY()) +
                                  roll_rate * (Rz * Ry * Eigen::Vector3d::UnitX());
  const Eigen::Matrix3d R_w_c = R_w_b * BodyToCamera();
  MotionState state;
  state.T_w_c = Pose(R_w_c, p);
  state.velocity_w = v;
  state.acceleration_w = a;
  state.angular_velocity_c = R_w_c.transpose() * omega_w;
  return state;
}

std::vector<LookAround> Trajectory::LookArounds() const {
  const auto ns = [this](double t) { return start_ns_ + static_cast<std::int64_t>(std::llround(t * 1e9)); };
  std::vector<LookAround> out;
  for (const Look& l : looks_) {
    LookAround a;
    a.start_ns = ns(l.t0);
    a.hold_start_ns = ns(l.t0 + l.rise);
    a.hold_end_ns = ns(l.t0 + l.rise + l.hold);
    a.end_ns = ns(l.t0 + 2.0 * l.rise + l.hold);
    a.at_wall = l.aimed;
    a.target_w = Eigen::Vector3d(l.target.x(), l.target.y(), z_);
    out.push_back(a);
  }
  return out;
}

std::vector<std::pair<std::int64_t, std::int64_t>> Trajectory::Stops() const {
  const auto ns = [this](double t) { return start_ns_ + static_cast<std::int64_t>(std::llround(t * 1e9)); };
  std::vector<std::pair<std::int64_t, std::int64_t>> out;
  for (const Stop& s : stops_) out.emplace_back(ns(s.t0), ns(std::min(s.t0 + s.duration, end_s_)));
  return out;
}

ImuBias DrawTurnOnBias(const ImuProfile& imu, Rng& rng) {
  ImuBias bias;
  for (int k = 0; k < 3; ++k) bias.accel[k] = imu.accel_bias_sigma * StandardNormal(rng);
  for (int k = 0; k < 3; ++k) bias.gyro[k] = imu.gyro_bias_sigma * StandardNormal(rng);
  return bias;
}

std::vector<ImuSample> SimulateImu(const Trajectory& trajectory, const ImuProfile& imu, Rng& rng,
                                   double timestamp_jitter_s) {
  const double dt = 1.0 / imu.rate_hz;
  const std::int64_t step_ns = static_cast<std::int64_t>(std::llround(dt * 1e9));
  const double gyro_sigma = imu.gyro_noise_density * std::sqrt(imu.rate_hz);
  const double accel_sigma = imu.accel_noise_density * std::sqrt(imu.rate_hz);
  const double gyro_walk = imu.gyro_bias_random_walk * std::sqrt(dt);
  const double accel_walk = imu.accel_bias_random_walk * std::sqrt(dt);
  const ImuBias turn_on = DrawTurnOnBias(imu, rng);
  Eigen::Vector3d gyro_bias = turn_on.gyro, accel_bias = turn_on.accel;
  const auto normal3 = [&rng] {
    const double x = StandardNormal(rng), y = StandardNormal(rng), z = StandardNormal(rng);
    return Eigen::Vector3d(x, y, z);
  };
  std::vector<ImuSample> samples;
  for (std::int64_t t = trajectory.start_ns(); t <= trajectory.end_ns(); t += step_ns) {
    const MotionState s = trajectory.StateAt(t);
    const Eigen::Matrix3d R_c_w = s.T_w_c.rotation().transpose();
    ImuSample sample;
    const double jitter = timestamp_jitter_s > 0.0 ? timestamp_jitter_s * StandardNormal(rng) : 0.0;
    sample.t_ns = std::max(t + static_cast<std::int64_t>(std::llround(jitter * 1e9)),
                           samples.empty() ? trajectory.start_ns() : samples.back().t_ns + 1);
    sample.accel = R_c_w * (s.acceleration_w + Eigen::Vector3d(0, 0, kGravity)) + accel_bias + accel_sigma * normal3();
    sample.gyro = s.angular_velocity_c + gyro_bias + gyro_sigma * normal3();
    samples.push_back(sample);
    gyro_bias += gyro_walk * normal3();
    accel_bias += accel_walk * normal3();
  }
  return samples;
}

std::vector<Eigen::Vector3d> WalkThroughSpaces(const scenes::Scene& scene, const std::vector<std::string>& only) {
  if (scene.spaces.empty()) throw InputError(scene.plan.source, "the scene has no spaces to walk through");
  std::vector<bool> allowed(scene.spaces.size(), only.empty());
  for (const std::string& name : only) {
    std::string known;
    bool found = false;
    for (size_t i = 0; i < scene.spaces.size(); ++i) {
      known += (i ? ", " : "") + scene.spaces[i].name;
      if (scene.spaces[i].name == name) allowed[i] = found = true;
    }
    if (!found) throw InputError(scene.plan.source, "no space '" + name + "' (spaces: " + known + ")", 0, "spaces");
  }
  constexpr double kInside = 0.35;  // m kept from the walls of a space
  const auto clamp_into = [&](const scenes::Space& s, Eigen::Vector2d p) {
    for (int k = 0; k < 2; ++k) {
      const double lo = s.min[k] + kInside, hi = s.max[k] - kInside;
      p[k] = lo <= hi ? std::clamp(p[k], lo, hi) : 0.5 * (s.min[k] + s.max[k]);
    }
    return p;
  };
  struct Door {
    Eigen::Vector2d centre;
    int a, b;  // spaces on the normal side and the other (-1 outside)
  };
  std::vector<Door> doors;
  for (const bim::Wall& w : scene.plan.walls) {
    for (const bim::Opening& o : w.openings) {
      if (o.kind != bim::OpeningKind::kDoor) continue;
      const Eigen::Vector3d c = w.start + (o.offset + 0.5 * o.width) * w.direction();
      const double reach = 0.5 * w.thickness + 0.3;
      int sides[2] = {-1, -1};
      for (int k = 0; k < 2; ++k) {
        const Eigen::Vector2d probe = (c + (k == 0 ? reach : -reach) * w.normal).head<2>();
        for (size_t i = 0; i < scene.spaces.size(); ++i) {
          if (scene.spaces[i].Contains(probe)) sides[k] = static_cast<int>(i);
        }
      }
      if (sides[0] >= 0 && sides[1] >= 0 && sides[0] != sides[1]) doors.push_back({c.head<2>(), sides[0], sides[1]});
    }
  }
  // The rectangle a round of a space follows: a metre inside its walls, a quarter of its size
  // where narrower. A room's round (`cap`) is at most kMaxRound a side, about its centre: a
  // person looks round a large room from its middle rather than walking along its walls.
  const auto round_of = [](const scenes::Space& space, bool cap) {
    const Eigen::Vector2d size = space.max - space.min;
    Eigen::Vector2d inset = (size / 4).cwiseMin(Eigen::Vector2d(1.0, 1.0));
    if (cap) inset = inset.cwiseMax((size.array() - kMaxRound).matrix() / 2);
    return std::make_pair(Eigen::Vector2d(space.min + inset), Eigen::Vector2d(space.max - inset));
  };
  // A room entered at `entry` (just inside a door) is walked round, as a person looks round a
  // room: in from the door to the round's side nearest it, along that side to a corner, round
  // the other three corners (counter-clockwise) and back along the door's side, then out. Every
  // turn is a corner of about 90 degrees, which the walk rounds while moving; turning back at
  // the room's centre made a turn on the spot of 180 degrees in every room. A room too small
  // for its corners to be rounded while walking (a round under kMinRound across) gets its
  // centre instead: there four corners would be four turns on the spot.
  const auto room_round = [&](const scenes::Space& space, const Eigen::Vector2d& entry) {
    const auto [lo, hi] = round_of(space, true);
    if ((hi - lo).minCoeff() < kMinRound) return std::vector<Eigen::Vector2d>{0.5 * (space.min + space.max)};
    const Eigen::Vector2d corner[4] = {lo, {hi.x(), lo.y()}, hi, {lo.x(), hi.y()}};  // counter-clockwise
    // The door's side of the space, and the corner that side's edge of the round runs towards
    // counter-clockwise: sides x-min, y-min, x-max, y-max lead to corners 0, 1, 2, 3.
    const double gap[4] = {entry.x() - space.min.x(), entry.y() - space.min.y(), space.max.x() - entry.x(),
                           space.max.y() - entry.y()};
    const int side = static_cast<int>(std::min_element(gap, gap + 4) - gap);
    Eigen::Vector2d in = entry.cwiseMax(lo).cwiseMin(hi);
    if (side % 2 == 0) {
      in.x() = side == 0 ? lo.x() : hi.x();
    } else {
      in.y() = side == 1 ? lo.y() : hi.y();
    }
    std::vector<Eigen::Vector2d> round = {in};
    for (int k = 0; k < 4; ++k) round.push_back(corner[(side + k) % 4]);
    round.push_back(in);
    // A door facing a corner of the round: the way in meets it there.
    std::vector<Eigen::Vector2d> kept;
    for (const Eigen::Vector2d& p : round) {
      if (kept.empty() || (p - kept.back()).norm() > 0.2) kept.push_back(p);
    }
    return kept;
  };
  std::vector<Eigen::Vector2d> path;
  std::set<int> visited;
  const double floor_z = scene.plan.walls.front().base_elevation();
  std::function<void(int, const Eigen::Vector2d*)> visit = [&](int s, const Eigen::Vector2d* entry) {
    visited.insert(s);
    const scenes::Space& space = scene.spaces[s];
    if (!space.corridor) {
      if (entry != nullptr) {
        const std::vector<Eigen::Vector2d> round = room_round(space, *entry);
        path.insert(path.end(), round.begin(), round.end());
      } else {
        path.push_back(0.5 * (space.min + space.max));
      }
    }
    for (const Door& d : doors) {
      const int next = d.a == s ? d.b : d.b == s ? d.a : -1;
      if (next < 0 || !allowed[next] || visited.count(next)) continue;
      const Eigen::Vector2d here = clamp_into(space, d.centre), there = clamp_into(scene.spaces[next], d.centre);
      path.insert(path.end(), {here, d.centre, there});
      visit(next, &there);
      path.insert(path.end(), {there, d.centre, here});
    }
  };
  // Start in the corridor when there is one (where the entrance is), else in the first space.
  int start = -1;
  for (size_t i = 0; i < scene.spaces.size(); ++i) {
    if (allowed[i] && (start < 0 || scene.spaces[i].corridor)) start = static_cast<int>(i);
  }
  if (scene.spaces[start].corridor && !doors.empty()) {
    path.push_back(clamp_into(scene.spaces[start], scene.spaces[start].min));
  }
  visit(start, nullptr);
  // Back to where the walk began, so that the tour is a circuit: repeated, it turns back once,
  // at its start, instead of at both of its ends.
  if (path.size() > 1 && (path.back() - path.front()).norm() > 0.2) path.push_back(path.front());
  const size_t wanted = static_cast<size_t>(std::count(allowed.begin(), allowed.end(), true));
  if (visited.size() != wanted) {
    throw InputError(scene.plan.source,
                     only.empty() ? "not every space is reachable through doors"
                                  : "the named spaces are not connected by doors among themselves",
                     0, only.empty() ? "" : "spaces");
  }
  if (visited.size() == 1) {
    // One space alone: a round along its walls, a metre inside them (less in a narrow space).
    const auto [lo, hi] = round_of(scene.spaces[start], false);
    path = {lo, {hi.x(), lo.y()}, hi, {lo.x(), hi.y()}, lo};
  }
  std::vector<Eigen::Vector3d> points;
  for (const Eigen::Vector2d& p : path) points.emplace_back(p.x(), p.y(), floor_z);
  return points;
}

}  // namespace bimslam::sim
