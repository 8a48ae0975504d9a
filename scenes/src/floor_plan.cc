#include "bimslam/scenes/floor_plan.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

#include "bimslam/core/input_error.h"
#include "bimslam/core/random.h"

namespace bimslam::scenes {
namespace {

constexpr double kMinRoom = 2.5;  // m, smallest room dimension
constexpr double kDoorWidth = 0.9;
constexpr double kDoorHeight = 2.1;
constexpr double kDoorClearance = 0.25;  // m between a door and a wall junction

struct Segment {
  Eigen::Vector2d a, b;
  double thickness;
};

struct Hole {
  Eigen::Vector2d centre;  // on the centre line
  bim::OpeningKind kind;
  double width, sill, height;
};

// Splits a straight wall a->b at the given positions along it (metres from a).
std::vector<Segment> Split(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double t, std::vector<double> cuts) {
  std::sort(cuts.begin(), cuts.end());
  std::vector<Segment> out;
  const Eigen::Vector2d d = (b - a).normalized();
  double from = 0.0;
  for (double c : cuts) {
    if (c <= from + 1e-9 || c >= (b - a).norm() - 1e-9) continue;
    out.push_back({a + from * d, a + c * d, t});
    from = c;
  }
  out.push_back({a + from * d, b, t});
  return out;
}

double SegmentLength(const Segment& s) { return (s.b - s.a).norm(); }

}  // namespace

std::vector<std::string> FloorPlanOptions::Validate() const {
  std::vector<std::string> problems;
  if (!(area_m2 > 0.0) || area_m2 > 5000.0) problems.push_back("area_m2 must be in (0, 5000]");
  if (spaces < 1 || spaces > 40) problems.push_back("spaces must be in [1, 40]");
  if (walls < 4 || walls > 400) problems.push_back("walls must be in [4, 400]");
  if (storey_height != 0.0 && (storey_height < 2.2 || storey_height > 6.0)) {
    problems.push_back("storey_height must be 0 (random) or in [2.2, 6] m");
  }
  return problems;
}

FloorPlan GenerateFloorPlan(const FloorPlanOptions& options) {
  const auto problems = options.Validate();
  if (!problems.empty()) throw InputError("floor plan", problems.front());
  Rng rng(options.seed);
  const int n = options.spaces;
  const bool corridor = n >= 3;
  const int rooms = corridor ? n - 1 : n;
  const double t_ext = UniformReal(rng, 0.25, 0.30);
  const double t_int = UniformReal(rng, 0.10, 0.15);
  const double height = options.storey_height > 0.0 ? options.storey_height : UniformReal(rng, 2.6, 3.2);
  // Footprint W x D with the rooms in a row along W: rooms need W >= rooms * 2.5 (+ walls) and
  // a depth D - c >= 2.5. The corridor gets 1.2-2.0 m, as much of that as the area allows.
  const double A = options.area_m2;
  const double step = kMinRoom + t_ext;  // narrowest room, centre line to centre line
  const double min_width = rooms * step + t_ext;
  const double walls_across = t_ext + (corridor ? t_int : 0.0);
  double c = 0.0;
  if (corridor) {
    const double c_max = std::min(2.0, A / min_width - kMinRoom - walls_across);
    c = c_max >= 1.2 ? UniformReal(rng, 1.2, c_max) : 1.2;
  }
  const double min_depth = kMinRoom + c + walls_across;
  // Aspect between 1 : 1 and 2.5 : 1 per row of rooms.
  const double w_lo = std::max(min_width, std::sqrt(A));
  const double w_hi = std::min(A / min_depth, std::sqrt(A * 2.5) * std::max(1.0, rooms / 2.0));
  if (w_lo > w_hi + 1e-9) {
    std::ostringstream why;
    why << "impossible layout: " << n << " spaces in " << A
        << " m2 leave rooms under 2.5 m across (need at least about " << std::ceil(min_width * min_depth) << " m2)";
    throw InputError("floor plan", why.str());
  }
  const double W = UniformReal(rng, w_lo, std::max(w_lo, w_hi));
  const double D = A / W;

  // Room boundaries along x: random widths, each at least kMinRoom + t_int.
  std::vector<double> weights(rooms);
  double weight_sum = 0.0;
  for (double& w : weights) weight_sum += (w = 0.5 + UniformUnit(rng));
  const double spare = W - min_width;
  std::vector<double> xs = {0.0};
  for (int i = 0; i < rooms; ++i) {
    xs.push_back(xs.back() + step + spare * weights[i] / weight_sum);
  }
  xs.back() = W;
  const double y_corr = D - c;  // corridor wall centre line (no corridor: y_corr = D)

  std::vector<Segment> segments;
  std::vector<Hole> holes;
  const std::vector<double> partitions(xs.begin() + 1, xs.end() - 1);
  // Base layout: exterior walls split at the junctions, corridor wall split at the partitions.
  std::vector<Segment> south = Split({0, 0}, {W, 0}, t_ext, partitions);
  std::vector<Segment> east =
      Split({W, 0}, {W, D}, t_ext, corridor ? std::vector<double>{y_corr} : std::vector<double>{});
  std::vector<Segment> north = Split(
      {W, D}, {0, D}, t_ext, corridor ? std::vector<double>{} : [&] {
        std::vector<double> cuts;
        for (double x : partitions) cuts.push_back(W - x);
        return cuts;
      }());
  std::vector<Segment> west = Split({0, D}, {0, 0}, t_ext, corridor ? std::vector<double>{c} : std::vector<double>{});
  std::vector<Segment> corridor_wall =
      corridor ? Split({0, y_corr}, {W, y_corr}, t_int, partitions) : std::vector<Segment>{};
  std::vector<Segment> inner;
  for (double x : partitions) inner.push_back({{x, 0}, {x, y_corr}, t_int});

  // Doors: one per room into the corridor (or through the partitions without one), and the
  // entrance; windows in the facade, one or two per room.
  for (int i = 0; i < rooms; ++i) {
    const double lo = xs[i] + t_int / 2 + kDoorClearance + kDoorWidth / 2;
    const double hi = xs[i + 1] - t_int / 2 - kDoorClearance - kDoorWidth / 2;
    if (corridor) {
      holes.push_back({{UniformReal(rng, lo, hi), y_corr}, bim::OpeningKind::kDoor, kDoorWidth, 0.0, kDoorHeight});
    }
    const double win = UniformReal(rng, 1.2, 1.8);
    const double wlo = xs[i] + t_int / 2 + 0.3 + win / 2, whi = xs[i + 1] - t_int / 2 - 0.3 - win / 2;
    if (whi > wlo) {
      holes.push_back({{UniformReal(rng, wlo, whi), 0.0}, bim::OpeningKind::kWindow, win, 0.9, 1.3});
    }
  }
  const double room_depth_lo = t_ext / 2 + kDoorClearance + kDoorWidth / 2;
  const double room_depth_hi = y_corr - t_int / 2 - kDoorClearance - kDoorWidth / 2;
  if (!corridor) {
    for (double x : partitions) {
      holes.push_back(
          {{x, UniformReal(rng, room_depth_lo, room_depth_hi)}, bim::OpeningKind::kDoor, kDoorWidth, 0.0, kDoorHeight});
    }
    holes.push_back(
        {{0.0, UniformReal(rng, room_depth_lo, room_depth_hi)}, bim::OpeningKind::kDoor, kDoorWidth, 0.0, kDoorHeight});
  } else {
    holes.push_back({{0.0, y_corr + c / 2}, bim::OpeningKind::kDoor, std::min(kDoorWidth, c - 0.2), 0.0, kDoorHeight});
  }

  // Adjust to the target wall count: merge collinear splits first, then split long walls.
  auto count = [&] {
    return south.size() + east.size() + north.size() + west.size() + corridor_wall.size() + inner.size();
  };
  auto merge = [](std::vector<Segment>& walls) {
    if (walls.size() > 1) walls = {{walls.front().a, walls.back().b, walls.front().thickness}};
  };
  for (std::vector<Segment>* group : {&south, &north, &corridor_wall, &east, &west}) {
    if (count() <= static_cast<size_t>(options.walls)) break;
    const size_t excess = count() - options.walls;
    if (group->size() - 1 <= excess) merge(*group);
  }
  if (count() > static_cast<size_t>(options.walls)) {
    throw InputError("floor plan", "impossible layout: " + std::to_string(n) + " spaces need at least " +
                                       std::to_string(count()) + " walls, " + std::to_string(options.walls) +
                                       " requested");
  }
  // A split point on a segment that keeps clear of its openings, or nullopt.
  auto split_point = [&](const Segment& seg) -> std::optional<double> {
    const double L = SegmentLength(seg);
    const Eigen::Vector2d d = (seg.b - seg.a) / L;
    std::vector<std::pair<double, double>> blocked;
    for (const Hole& h : holes) {
      const Eigen::Vector2d rel = h.centre - seg.a;
      if (std::abs(rel.x() * d.y() - rel.y() * d.x()) > 1e-6) continue;
      const double along = rel.dot(d);
      blocked.emplace_back(along - h.width / 2 - kDoorClearance, along + h.width / 2 + kDoorClearance);
    }
    for (double candidate : {0.5 * L, 0.35 * L, 0.65 * L, 0.25 * L, 0.75 * L}) {
      bool free = candidate >= 1.0 && candidate <= L - 1.0;
      for (const auto& [lo, hi] : blocked) free = free && (candidate < lo || candidate > hi);
      if (free) return candidate;
    }
    return std::nullopt;
  };
  while (count() < static_cast<size_t>(options.walls)) {
    // Split the longest splittable segment (BIM authors split long walls too).
    std::vector<Segment>* best_group = nullptr;
    size_t best = 0;
    double best_length = 0.0, best_at = 0.0;
    for (std::vector<Segment>* group : {&north, &south, &east, &west, &corridor_wall, &inner}) {
      for (size_t i = 0; i < group->size(); ++i) {
        const double L = SegmentLength((*group)[i]);
        if (L <= best_length) continue;
        if (const auto at = split_point((*group)[i])) {
          best_group = group;
          best = i;
          best_length = L;
          best_at = *at;
        }
      }
    }
    if (!best_group) {
      throw InputError("floor plan",
                       "cannot reach " + std::to_string(options.walls) + " walls: no wall left long enough to split");
    }
    const Segment s = (*best_group)[best];
    const Eigen::Vector2d cut = s.a + best_at * (s.b - s.a).normalized();
    (*best_group)[best] = {s.a, cut, s.thickness};
    best_group->insert(best_group->begin() + best + 1, Segment{cut, s.b, s.thickness});
  }

  FloorPlan plan;
  plan.model.source = "generated";
  plan.model.schema = "bimslam-floor-plan";
  plan.model.units = "m";
  plan.model.storeys = {{"L0", "Generated storey", 0.0}};
  int id = 1;
  for (const std::vector<Segment>* group : {&south, &east, &north, &west, &corridor_wall, &inner}) {
    for (const Segment& s : *group) {
      bim::Wall w;
      char name[16];
      std::snprintf(name, sizeof(name), "W%02d", id++);
      w.id = name;
      w.name = group == &inner ? "partition" : group == &corridor_wall ? "corridor wall" : "facade";
      w.start = {s.a.x(), s.a.y(), 0.0};
      w.end = {s.b.x(), s.b.y(), 0.0};
      w.height = height;
      w.thickness = s.thickness;
      w.normal = bim::Wall::NormalFor(w.start, w.end);
      w.storey = "L0";
      const Eigen::Vector2d d = (s.b - s.a).normalized();
      for (const Hole& h : holes) {
        const Eigen::Vector2d rel = h.centre - s.a;
        const double along = rel.dot(d);
        const double across = std::abs(rel.x() * d.y() - rel.y() * d.x());
        if (across > 1e-6 || along - h.width / 2 < -1e-9 || along + h.width / 2 > SegmentLength(s) + 1e-9) continue;
        bim::Opening o;
        o.id = w.id + (h.kind == bim::OpeningKind::kDoor ? "-door" : "-window") + std::to_string(w.openings.size() + 1);
        o.kind = h.kind;
        o.offset = along - h.width / 2;
        o.width = h.width;
        o.sill = h.sill;
        o.height = h.height;
        w.openings.push_back(o);
      }
      plan.model.walls.push_back(w);
    }
  }
  // A door split by a wall joint would be lost: every hole must have landed in a wall.
  size_t placed = 0;
  for (const bim::Wall& w : plan.model.walls) placed += w.openings.size();
  if (placed != holes.size()) {
    throw InputError("floor plan", "an opening fell on a wall joint; try another seed or wall count");
  }

  for (int i = 0; i < rooms; ++i) {
    Space s;
    s.name = "room " + std::to_string(i + 1);
    s.min = {xs[i] + (i == 0 ? t_ext : t_int) / 2, t_ext / 2};
    s.max = {xs[i + 1] - (i + 1 == rooms ? t_ext : t_int) / 2, corridor ? y_corr - t_int / 2 : D - t_ext / 2};
    plan.spaces.push_back(s);
  }
  if (corridor) {
    Space s;
    s.name = "corridor";
    s.corridor = true;
    s.min = {t_ext / 2, y_corr + t_int / 2};
    s.max = {W - t_ext / 2, D - t_ext / 2};
    plan.spaces.push_back(s);
  }
  return plan;
}

const std::vector<Preset>& Presets() {
  // Walls and spaces as the paper's table gives them; areas of its largest sequence per site.
  static const std::vector<Preset> presets = {
      {"office1", {113.0, 4, 13, 2.8, 101}, Stage::kFinished, "offices, 4 spaces, 113 m2"},
      {"office2", {168.0, 4, 12, 3.0, 102}, Stage::kFinished, "offices, 4 spaces, 168 m2"},
      {"cs1", {48.0, 5, 16, 2.7, 103}, Stage::kCsEarly, "construction site, early phase, 48 m2"},
      {"cs2-mid", {68.0, 5, 17, 2.7, 104}, Stage::kCsMid, "construction site, mid phase, 68 m2"},
      {"cs3-furn", {95.0, 4, 13, 2.8, 105}, Stage::kCsFurn, "construction site, near finished, 95 m2"},
  };
  return presets;
}

const Preset& FindPreset(const std::string& name) {
  std::string known;
  for (const Preset& p : Presets()) {
    if (p.name == name) return p;
    known += (known.empty() ? "" : ", ") + p.name;
  }
  throw InputError("--preset", "unknown preset '" + name + "' (known: " + known + ")");
}

}  // namespace bimslam::scenes
