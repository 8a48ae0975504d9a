#include "bimslam/scenes/details.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "placement.h"

namespace bimslam::scenes {
namespace internal {
namespace {

const V3 kUp = V3::UnitZ();

// Decals stand this far off their surface: enough for the ray tracer to see them first, too
// little for the depth sensor to tell.
constexpr double kDecalOffset = 0.001;

// A wall face's frame: x along the face as seen from the room, y out of it, z up; origin on the
// face at the wall's start, floor level. A point `a` along the wall has x = AlongX(side, a).
Anchor FaceFrame(const bim::Wall& w, int side) {
  const V3 along = side > 0 ? w.direction() : V3(-w.direction());
  return Anchor{w.start + 0.5 * w.thickness * side * w.normal, along, side * w.normal, w.length(), 0.0, false};
}
double AlongX(int side, double a) { return side > 0 ? a : -a; }
// The left end (in x) of the stretch [a0, a1] of the wall.
double LeftX(int side, double a0, double a1) { return side > 0 ? a0 : -a1; }

MeshBuilder NewDetail(ClutterContext& c, const std::string& kind, MaterialKind material, SemanticClass semantic,
                      SurfaceLabel* label = nullptr) {
  const SurfaceLabel l = ItemLabel(c, semantic);
  if (label) *label = l;
  return c.out.NewMesh(kDetailMeshPrefix + kind, material, l);
}

// A flat rectangle on a wall face, in the face's frame.
void WallDecal(MeshBuilder& b, const Anchor& f, double x0, double z0, double sx, double sz) {
  b.OrientedQuad(At(f, x0, kDecalOffset, z0), At(f, x0 + sx, kDecalOffset, z0), At(f, x0 + sx, kDecalOffset, z0 + sz),
                 At(f, x0, kDecalOffset, z0 + sz), f.y, f.x);
}

// A flat strip of `width` on a wall face from (x0, z0) to (x1, z1).
void WallStrip(MeshBuilder& b, const Anchor& f, double x0, double z0, double x1, double z1, double width) {
  const V3 p0 = At(f, x0, kDecalOffset, z0), p1 = At(f, x1, kDecalOffset, z1);
  const V3 e = (p1 - p0).normalized(), side = 0.5 * width * f.y.cross(e).normalized();
  b.OrientedQuad(p0 - side, p1 - side, p1 + side, p0 + side, f.y, e);
}

// A flat strip of `width` on the floor at height z from p0 to p1 (their z is ignored).
void FloorStrip(MeshBuilder& b, const V3& p0, const V3& p1, double width, double z) {
  V3 a = p0, c = p1;
  a.z() = c.z() = z + kDecalOffset;
  const V3 e = (c - a).normalized(), side = 0.5 * width * kUp.cross(e).normalized();
  b.OrientedQuad(a - side, c - side, c + side, a + side, kUp, e);
}

double Chance(const ClutterContext& c, double p) { return std::min(1.0, p * c.density); }

// Openings that reach the floor (doors and door-high gaps), clipped to what stands of the wall.
bool IsDoorway(const bim::Opening& o) { return o.kind == bim::OpeningKind::kDoor || o.sill < 0.05; }
bool OpeningStands(const bim::Wall& w, const WallBuild& b, const bim::Opening& o) {
  return !b.studs_only && o.offset >= 0.0 && o.offset + o.width <= w.length() * b.built_length_fraction &&
         o.sill + o.height + 0.1 <= w.height * b.built_height_fraction;
}

size_t IndexOf(const DetailSite& site, const bim::Wall* w) { return static_cast<size_t>(w - site.built.data()); }

// Runs of a face between its doorways, [a0, a1] along the wall.
std::vector<std::pair<double, double>> RunsBetweenDoors(const bim::Wall& w, double length) {
  std::vector<std::pair<double, double>> runs = {{0.0, length}};
  for (const bim::Opening& o : w.openings) {
    if (!IsDoorway(o)) continue;
    std::vector<std::pair<double, double>> next;
    for (const auto& [r0, r1] : runs) {
      if (o.offset > r0) next.emplace_back(r0, std::min(r1, o.offset));
      if (o.offset + o.width < r1) next.emplace_back(std::max(r0, o.offset + o.width), r1);
    }
    runs = next;
  }
  return runs;
}

// Is the height z at `a` along the wall inside one of its openings?
bool InOpening(const bim::Wall& w, double a, double z, double margin) {
  for (const bim::Opening& o : w.openings) {
    if (a > o.offset - margin && a < o.offset + o.width + margin && z > o.sill - margin &&
        z < o.sill + o.height + margin) {
      return true;
    }
  }
  return false;
}

// Maximal runs of [from, to] clear of `blocked`, sampled every `step` or less; runs shorter than
// `min_length` are dropped.
template <typename Blocked>
std::vector<std::pair<double, double>> FreeRuns(double from, double to, double step, double min_length,
                                                Blocked blocked) {
  std::vector<std::pair<double, double>> runs;
  const int n = std::max(1, static_cast<int>(std::ceil((to - from) / step)));
  int first = -1;
  for (int k = 0; k <= n + 1; ++k) {
    const bool clear = k <= n && !blocked(from + (to - from) * k / n);
    if (clear && first < 0) first = k;
    if (!clear && first >= 0) {
      const double t0 = from + (to - from) * first / n, t1 = from + (to - from) * (k - 1) / n;
      if (t1 - t0 >= min_length) runs.emplace_back(t0, t1);
      first = -1;
    }
  }
  return runs;
}

// --- finished rooms ------------------------------------------------------------------------

void AddSkirting(ClutterContext& c, const DetailSite& site) {
  for (const auto& [w, side] : c.placer.IndoorFaces()) {
    const WallBuild& b = site.builds[IndexOf(site, w)];
    if (b.studs_only) continue;
    const Anchor f = FaceFrame(*w, side);
    MeshBuilder skirting = NewDetail(c, "skirting", MaterialKind::kWood, SemanticClass::kFixture);
    for (const auto& [r0, r1] : RunsBetweenDoors(*w, w->length() * b.built_length_fraction)) {
      if (r1 - r0 < 0.05) continue;
      AddBoxAt(skirting, f, LeftX(side, r0, r1), 0.0, 0.0, r1 - r0, 0.015, 0.08);
    }
  }
}

// Door frames: architraves round the opening on each indoor face (finished rooms), or the bare
// steel frame of a site; the light switch on the latch side and a room sign on corridor faces.
void AddDoorDetails(ClutterContext& c, const DetailSite& site) {
  const bool finished = site.stage == Stage::kFinished || site.stage == Stage::kCsFurn;
  for (const auto& [w, side] : c.placer.IndoorFaces()) {
    const WallBuild& b = site.builds[IndexOf(site, w)];
    const Anchor f = FaceFrame(*w, side);
    for (const bim::Opening& o : w->openings) {
      if (!IsDoorway(o) || !OpeningStands(*w, b, o)) continue;
      const double width = finished ? 0.07 : 0.05, proud = finished ? 0.015 : 0.008;
      const double left = LeftX(side, o.offset, o.offset + o.width);
      MeshBuilder frame = NewDetail(c, finished ? "architrave" : "door-frame",
                                    finished ? MaterialKind::kWood : MaterialKind::kMetal, SemanticClass::kDoor);
      AddBoxAt(frame, f, left - width, 0.0, 0.0, width, proud, o.height);
      AddBoxAt(frame, f, left + o.width, 0.0, 0.0, width, proud, o.height);
      AddBoxAt(frame, f, left - width, 0.0, o.height, o.width + 2 * width, proud, width);
      c.placer.Reserve(w, side, ClutterPlacer::kWallLayer, o.offset - 0.35, o.offset + o.width + 0.35);
      if (!finished) continue;
      // The switch sits a hand's width beyond the architrave on the latch side.
      const bool latch_left = UniformUnit(c.rng) < 0.5;
      const double plate = 0.08;
      const double x = latch_left ? left - width - 0.1 - plate : left + o.width + width + 0.1;
      if (UniformUnit(c.rng) < Chance(c, 0.85)) {
        SurfaceLabel label;
        MeshBuilder sw = NewDetail(c, "switch", MaterialKind::kFitting, SemanticClass::kFixture, &label);
        AddBoxAt(sw, f, x, 0.0, 1.02, plate, 0.012, plate);
        MeshBuilder rocker = MorePart(c, "switch", MaterialKind::kFitting, label);
        AddBoxAt(rocker, f, x + 0.015, 0.012, 1.035, plate - 0.03, 0.006, plate - 0.03);
      }
      if (c.placer.CorridorAt(w, side, o.offset + 0.5 * o.width) && UniformUnit(c.rng) < Chance(c, 0.8)) {
        MeshBuilder sign = NewDetail(c, "room-sign", MaterialKind::kDocument, SemanticClass::kFixture);
        const double sx = latch_left ? x - 0.02 : x + plate + 0.02 - 0.15;
        AddBoxAt(sign, f, sx, 0.0, 1.45, 0.15, 0.004, 0.15);
      }
    }
  }
}

// Panel radiators under the windows of finished rooms, with their feed pipes.
void AddRadiators(ClutterContext& c, const DetailSite& site) {
  for (const auto& [w, side] : c.placer.IndoorFaces()) {
    const WallBuild& b = site.builds[IndexOf(site, w)];
    const Anchor f = FaceFrame(*w, side);
    for (const bim::Opening& o : w->openings) {
      if (IsDoorway(o) || o.sill < 0.55 || !OpeningStands(*w, b, o)) continue;
      if (UniformUnit(c.rng) >= Chance(c, 0.9)) continue;
      const double width = std::min(o.width - 0.1, UniformReal(c.rng, 1.0, 1.6));
      if (width < 0.4) continue;
      const double a0 = o.offset + 0.5 * (o.width - width);
      const double x = LeftX(side, a0, a0 + width);
      const double top = std::min(0.75, o.sill - 0.1);
      SurfaceLabel label;
      MeshBuilder panel = NewDetail(c, "radiator", MaterialKind::kRadiator, SemanticClass::kFixture, &label);
      AddBoxAt(panel, f, x, 0.05, 0.15, width, 0.03, top - 0.15);  // back panel
      AddBoxAt(panel, f, x, 0.11, 0.15, width, 0.03, top - 0.15);  // front panel
      MeshBuilder fittings = MorePart(c, "radiator", MaterialKind::kMetal, label);
      for (double bx : {x + 0.1, x + width - 0.14}) AddBoxAt(fittings, f, bx, 0.0, top - 0.12, 0.04, 0.05, 0.04);
      const double pipe_x = x + (UniformUnit(c.rng) < 0.5 ? 0.05 : width - 0.05);
      fittings.Cylinder(At(f, pipe_x, 0.09, 0.0), At(f, pipe_x, 0.09, 0.15), 0.011, 8);
      c.placer.Reserve(w, side, ClutterPlacer::kFloorLayer, a0 - 0.1, a0 + width + 0.1);
    }
  }
}

void AddSockets(ClutterContext& c, double per_10m) {
  for (int i = Count(c, per_10m); i > 0; --i) {
    const bool twin = UniformUnit(c.rng) < 0.5;
    const double width = twin ? 0.16 : 0.08;
    const auto a = c.placer.Find(width, 0.02, ClutterPlacer::kFixtureLayer);
    if (!a) continue;
    const double z = UniformUnit(c.rng) < 0.7 ? 0.3 : 1.1;  // at the skirting, or above the desks
    SurfaceLabel label;
    MeshBuilder plate = NewDetail(c, "socket", MaterialKind::kFitting, SemanticClass::kFixture, &label);
    AddBoxAt(plate, *a, 0.0, 0.0, z, width, 0.01, 0.08);
    MeshBuilder holes = MorePart(c, "socket", MaterialKind::kRubber, label);
    for (double x0 = 0.0; x0 < width - 1e-6; x0 += 0.08) {
      for (double hx : {0.026, 0.046}) AddBoxAt(holes, *a, x0 + hx, 0.01, z + 0.032, 0.008, 0.001, 0.016);
    }
  }
}

void AddOnWall(ClutterContext& c, const char* kind, double w, double h, double z, double t, MaterialKind material) {
  const auto a = c.placer.Find(w, 0.02, ClutterPlacer::kWallLayer);
  if (!a) return;
  MeshBuilder item = NewDetail(c, kind, material, SemanticClass::kFixture);
  AddBoxAt(item, *a, 0.0, 0.0, z, w, t, h);
}

void AddNoticeBoards(ClutterContext& c, double per_10m) {
  for (int i = Count(c, per_10m); i > 0; --i) {
    const double width = UniformReal(c.rng, 0.6, 1.2), height = UniformReal(c.rng, 0.45, 0.9);
    const auto a = c.placer.Find(width, 0.02, ClutterPlacer::kWallLayer);
    if (!a) continue;
    const double z = UniformReal(c.rng, 1.0, 1.3);
    SurfaceLabel label;
    MeshBuilder board = NewDetail(c, "notice-board", MaterialKind::kCork, SemanticClass::kFixture, &label);
    AddBoxAt(board, *a, 0.0, 0.0, z, width, 0.012, height);
    MeshBuilder papers = MorePart(c, "notice-board", MaterialKind::kDocument, label);
    for (int k = 2 + static_cast<int>(UniformIndex(c.rng, 4)); k > 0; --k) {
      const bool landscape = UniformUnit(c.rng) < 0.3;
      const double pw = landscape ? 0.297 : 0.21, ph = landscape ? 0.21 : 0.297;
      if (pw > width - 0.04 || ph > height - 0.04) continue;
      AddBoxAt(papers, *a, UniformReal(c.rng, 0.02, width - pw - 0.02), 0.012,
               z + UniformReal(c.rng, 0.02, height - ph - 0.02), pw, 0.001, ph);
    }
  }
}

void AddExtinguishers(ClutterContext& c, double per_10m) {
  for (int i = Count(c, per_10m); i > 0; --i) {
    const auto a = c.placer.Find(0.22, 0.2, ClutterPlacer::kFixtureLayer);
    if (!a) continue;
    SurfaceLabel label;
    MeshBuilder body = NewDetail(c, "extinguisher", MaterialKind::kSignalRed, SemanticClass::kFixture, &label);
    body.Cylinder(At(*a, 0.11, 0.1, 0.35), At(*a, 0.11, 0.1, 0.85), 0.075, 12);
    AddBoxAt(body, *a, 0.01, 0.0, 1.55, 0.2, 0.003, 0.2);  // its sign
    MeshBuilder head = MorePart(c, "extinguisher", MaterialKind::kRubber, label);
    head.Cylinder(At(*a, 0.11, 0.1, 0.85), At(*a, 0.11, 0.1, 0.95), 0.025, 8);
    AddBoxAt(head, *a, 0.08, 0.0, 0.7, 0.06, 0.03, 0.05);  // bracket
  }
}

void AddScuffs(ClutterContext& c, double per_10m) {
  for (int i = Count(c, per_10m); i > 0; --i) {
    const double width = UniformReal(c.rng, 0.06, 0.35);
    const auto a = c.placer.Find(width, 0.0, ClutterPlacer::kMarkLayer);
    if (!a) continue;
    // Shoes and mops rub just above the skirting; chair backs at their height.
    const double z = UniformUnit(c.rng) < 0.65 ? UniformReal(c.rng, 0.1, 0.35) : UniformReal(c.rng, 0.62, 0.82);
    MeshBuilder scuff = NewDetail(c, "scuff", MaterialKind::kScuff, SemanticClass::kMark);
    WallDecal(scuff, *a, 0.0, z, width, UniformReal(c.rng, 0.01, 0.05));
  }
}

// --- sites -----------------------------------------------------------------------------------

// Snapped chalk lines: partition layout on the floor parallel to the faces, and the datum line
// a metre above the finished floor on the walls, with ticks.
void AddChalkLines(ClutterContext& c, const DetailSite& site) {
  for (const auto& [w, side] : c.placer.IndoorFaces()) {
    const WallBuild& b = site.builds[IndexOf(site, w)];
    const double length = w->length() * b.built_length_fraction;
    if (UniformUnit(c.rng) < Chance(c, 0.5) && length > 1.0) {
      MeshBuilder line = NewDetail(c, "chalk-line", MaterialKind::kChalk, SemanticClass::kMark);
      const double off = UniformReal(c.rng, 0.15, 0.8);
      const V3 out = side * w->normal * (0.5 * w->thickness + off);
      FloorStrip(line, w->start + 0.2 * w->direction() + out, w->start + (length - 0.2) * w->direction() + out, 0.008,
                 w->start.z());
    }
    if (b.studs_only || w->height * b.built_height_fraction < 1.2 || UniformUnit(c.rng) >= Chance(c, 0.7)) continue;
    const Anchor f = FaceFrame(*w, side);
    MeshBuilder datum = NewDetail(c, "chalk-line", MaterialKind::kChalk, SemanticClass::kMark);
    for (const auto& [r0, r1] : RunsBetweenDoors(*w, length)) {
      if (r1 - r0 < 0.3) continue;
      // Windows cut the line too.
      for (const auto& [a0, a1] :
           FreeRuns(r0 + 0.05, r1 - 0.05, 0.05, 0.2, [&](double a) { return InOpening(*w, a, 1.0, 0.05); })) {
        WallStrip(datum, f, AlongX(side, a0), 1.0, AlongX(side, a1), 1.0, 0.005);
      }
      for (double a = r0 + UniformReal(c.rng, 0.3, 1.0); a < r1 - 0.2; a += UniformReal(c.rng, 0.8, 1.6)) {
        if (!InOpening(*w, a, 1.0, 0.1)) WallStrip(datum, f, AlongX(side, a), 0.96, AlongX(side, a), 1.06, 0.005);
      }
    }
  }
}

// Sprayed marks: crosses and arrows on the floor near walls, crosses and boxes on the walls.
void AddSprayMarks(ClutterContext& c, double per_10m) {
  for (int i = Count(c, per_10m); i > 0; --i) {
    const auto a = c.placer.Find(0.4, 0.0, ClutterPlacer::kMarkLayer);
    if (!a) continue;
    MeshBuilder mark = NewDetail(c, "spray-mark", MaterialKind::kSprayPaint, SemanticClass::kMark);
    const double s = UniformReal(c.rng, 0.12, 0.2), width = UniformReal(c.rng, 0.02, 0.035);
    if (UniformUnit(c.rng) < 0.6) {
      const double y = UniformReal(c.rng, 0.3, 1.0);
      const V3 centre = At(*a, 0.2, y, 0.0);
      const double turn = UniformReal(c.rng, 0.0, M_PI);
      const V3 e1 = std::cos(turn) * a->x + std::sin(turn) * a->y, e2 = kUp.cross(e1);
      FloorStrip(mark, centre - s * e1, centre + s * e1, width, a->origin.z());
      FloorStrip(mark, centre - s * e2, centre + s * e2, width, a->origin.z());
      continue;
    }
    const double z = UniformReal(c.rng, 0.4, 1.9);
    if (UniformUnit(c.rng) < 0.5) {
      WallStrip(mark, *a, 0.2 - s, z - s, 0.2 + s, z + s, width);
      WallStrip(mark, *a, 0.2 - s, z + s, 0.2 + s, z - s, width);
    } else {  // a box round where a service will pass
      WallStrip(mark, *a, 0.2 - s, z - s, 0.2 + s, z - s, width);
      WallStrip(mark, *a, 0.2 + s, z - s, 0.2 + s, z + s, width);
      WallStrip(mark, *a, 0.2 + s, z + s, 0.2 - s, z + s, width);
      WallStrip(mark, *a, 0.2 - s, z + s, 0.2 - s, z - s, width);
    }
  }
}

// Cast walls keep the traces of their formwork: tie holes in a grid and the panel joints.
void AddFormworkTraces(ClutterContext& c, const DetailSite& site) {
  for (const auto& [w, side] : c.placer.IndoorFaces()) {
    const size_t index = IndexOf(site, w);
    const WallBuild& b = site.builds[index];
    if (b.studs_only || site.wall_material[index] != MaterialKind::kBareConcrete) continue;
    if (UniformUnit(c.rng) >= Chance(c, 0.9)) continue;
    const double length = w->length() * b.built_length_fraction, height = w->height * b.built_height_fraction;
    const Anchor f = FaceFrame(*w, side);
    const double panel = UniformUnit(c.rng) < 0.5 ? 1.35 : 0.9;
    const double phase = UniformReal(c.rng, 0.0, panel);
    MeshBuilder joints = NewDetail(c, "formwork-joint", MaterialKind::kRubber, SemanticClass::kMark);
    for (double a = phase; a < length - 0.05; a += panel) {
      for (const auto& [z0, z1] :
           FreeRuns(0.0, height, 0.05, 0.1, [&](double z) { return InOpening(*w, a, z, 0.01); })) {
        WallStrip(joints, f, AlongX(side, a), z0, AlongX(side, a), z1, 0.003);
      }
    }
    MeshBuilder holes = NewDetail(c, "tie-holes", MaterialKind::kRubber, SemanticClass::kMark);
    for (double a = phase + 0.5 * panel - 0.25 * panel; a < length - 0.1; a += 0.5 * panel) {
      for (double z = 0.3; z < height - 0.15; z += 0.75) {
        if (a < 0.1 || InOpening(*w, a, z, 0.05)) continue;
        WallDecal(holes, f, AlongX(side, a) - 0.0125, z - 0.0125, 0.025, 0.025);
      }
    }
  }
}

void AddTape(ClutterContext& c, double per_10m) {
  for (int i = Count(c, per_10m); i > 0; --i) {
    const double length = UniformReal(c.rng, 0.1, 0.6);
    const auto a = c.placer.Find(length, 0.0, ClutterPlacer::kMarkLayer);
    if (!a) continue;
    MeshBuilder tape = NewDetail(c, "tape", MaterialKind::kTape, SemanticClass::kMark);
    const double z = UniformReal(c.rng, 0.3, 2.0), tilt = UniformReal(c.rng, -0.4, 0.4) * length;
    WallStrip(tape, *a, 0.0, z, length, z + tilt, 0.05);
  }
}

// Anchor bolts and plates on the walls; threaded rods hanging from the slab for the services.
void AddAnchors(ClutterContext& c, double per_10m) {
  for (int i = Count(c, per_10m); i > 0; --i) {
    const auto a = c.placer.Find(0.3, 0.05, ClutterPlacer::kFixtureLayer);
    if (!a) continue;
    MeshBuilder anchor = NewDetail(c, "anchor", MaterialKind::kMetal, SemanticClass::kFixture);
    if (UniformUnit(c.rng) < 0.5) {
      const double z = UniformReal(c.rng, 0.4, std::min(2.2, c.ceiling - 0.3));
      AddBoxAt(anchor, *a, 0.05, 0.0, z - 0.06, 0.2, 0.006, 0.12);  // a base plate
      for (double x : {0.08, 0.22}) {
        for (double dz : {-0.035, 0.035}) anchor.Cylinder(At(*a, x, 0.0, z + dz), At(*a, x, 0.045, z + dz), 0.007, 6);
      }
    } else {
      const double y = UniformReal(c.rng, 0.2, 0.6), drop = UniformReal(c.rng, 0.25, 0.6);
      for (double x : {0.0, 0.3}) anchor.Cylinder(At(*a, x, y, c.ceiling), At(*a, x, y, c.ceiling - drop), 0.005, 6);
    }
  }
}

// Cables dropping from the slab to a box, and runs along the top of the walls.
void AddCables(ClutterContext& c, double drops_per_10m, double runs_per_10m) {
  for (int i = Count(c, drops_per_10m); i > 0; --i) {
    const auto a = c.placer.Find(0.1, 0.03, ClutterPlacer::kFixtureLayer);
    if (!a) continue;
    const double end = UniformUnit(c.rng) < 0.5 ? 0.3 : 1.05;
    const MaterialKind sheath = UniformUnit(c.rng) < 0.6 ? MaterialKind::kRubber : MaterialKind::kFitting;
    MeshBuilder cable = NewDetail(c, "cable", sheath, SemanticClass::kPipe);
    const int count = 1 + static_cast<int>(UniformIndex(c.rng, 3));
    for (int k = 0; k < count; ++k) {
      const double x = 0.035 + 0.012 * k;
      cable.Cylinder(At(*a, x, 0.012, c.ceiling), At(*a, x, 0.012, end + 0.07), 0.005, 6);
    }
    MeshBuilder box = NewDetail(c, "back-box", MaterialKind::kFitting, SemanticClass::kFixture);
    AddBoxAt(box, *a, 0.015, 0.0, end, 0.07, 0.035, 0.07);
  }
  for (int i = Count(c, runs_per_10m); i > 0; --i) {
    const double length = UniformReal(c.rng, 1.0, 3.0);
    const auto a = c.placer.Find(length, 0.05, ClutterPlacer::kFixtureLayer);
    if (!a) continue;
    MeshBuilder cable = NewDetail(c, "cable", MaterialKind::kRubber, SemanticClass::kPipe);
    const double z = c.ceiling - UniformReal(c.rng, 0.05, 0.2);
    for (int k = 1 + static_cast<int>(UniformIndex(c.rng, 3)); k > 0; --k) {
      cable.Cylinder(At(*a, 0.0, 0.012, z - 0.013 * k), At(*a, length, 0.012, z - 0.013 * k), 0.005, 6);
    }
  }
}

// Stacked materials: blocks on the floor in courses, cement bags, bundles of studs on bearers.
void AddMaterialStacks(ClutterContext& c, double per_10m, bool studs) {
  for (int i = Count(c, per_10m); i > 0; --i) {
    if (studs) {
      const double length = UniformReal(c.rng, 2.4, 3.0);
      const auto a = c.placer.Find(length, 0.35);
      if (!a) continue;
      SurfaceLabel label;
      MeshBuilder bearers = NewDetail(c, "material-stack", MaterialKind::kWood, SemanticClass::kClutter, &label);
      for (double x : {0.3, length - 0.4}) AddBoxAt(bearers, *a, x, 0.02, 0.0, 0.1, 0.32, 0.06);
      MeshBuilder bundle = MorePart(c, "material-stack", MaterialKind::kMetal, label);
      const int per_layer = 4 + static_cast<int>(UniformIndex(c.rng, 3));
      const int layers = 1 + static_cast<int>(UniformIndex(c.rng, 3));
      for (int l = 0; l < layers; ++l) {
        for (int k = 0; k < per_layer; ++k)
          AddBoxAt(bundle, *a, 0.0, 0.04 + 0.055 * k, 0.06 + 0.052 * l, length, 0.05, 0.05);
      }
      continue;
    }
    if (UniformUnit(c.rng) < 0.6) {
      const auto a = c.placer.Find(1.25, 0.45);
      if (!a) continue;
      MeshBuilder blocks = NewDetail(c, "material-stack", MaterialKind::kMasonry, SemanticClass::kClutter);
      const int courses = 2 + static_cast<int>(UniformIndex(c.rng, 4));
      for (int l = 0; l < courses; ++l) {
        for (int col = 0; col < 3; ++col) {
          for (int row = 0; row < 2; ++row)
            AddBoxAt(blocks, *a, 0.02 + 0.4 * col, 0.02 + 0.2 * row, 0.195 * l, 0.39, 0.19, 0.19);
        }
      }
    } else {
      const auto a = c.placer.Find(0.9, 0.7);
      if (!a) continue;
      MeshBuilder bags = NewDetail(c, "material-stack", MaterialKind::kDocument, SemanticClass::kClutter);
      for (int l = 2 + static_cast<int>(UniformIndex(c.rng, 6)); l > 0; --l) {
        AddBoxAt(bags, *a, 0.05 + UniformReal(c.rng, -0.03, 0.03), 0.05 + UniformReal(c.rng, -0.03, 0.03),
                 0.11 * (l - 1), 0.42, 0.62, 0.11);
      }
    }
  }
}

}  // namespace

void AddSurfaceDetails(ClutterContext& c, const DetailSite& site) {
  switch (site.stage) {
    case Stage::kFinished:
      AddSkirting(c, site);
      AddDoorDetails(c, site);
      AddRadiators(c, site);
      AddSockets(c, 3.0);
      AddNoticeBoards(c, 0.4);
      for (int i = Count(c, 1.0); i > 0; --i)
        AddOnWall(c, "poster", 0.6, 0.85, UniformReal(c.rng, 1.1, 1.5), 0.005, MaterialKind::kPrint);
      for (int i = Count(c, 0.6); i > 0; --i) AddOnWall(c, "sign", 0.3, 0.15, 1.9, 0.01, MaterialKind::kPrint);
      AddExtinguishers(c, 0.25);
      AddScuffs(c, 4.0);
      break;
    case Stage::kCsFurn:
      AddSkirting(c, site);
      AddDoorDetails(c, site);
      AddRadiators(c, site);
      AddSockets(c, 2.0);
      AddTape(c, 1.0);
      AddScuffs(c, 1.5);
      break;
    case Stage::kCsMid:
      AddDoorDetails(c, site);
      AddChalkLines(c, site);
      AddSprayMarks(c, 1.5);
      AddTape(c, 1.0);
      AddCables(c, 1.5, 0.8);
      AddAnchors(c, 0.8);
      AddMaterialStacks(c, 0.4, true);
      break;
    case Stage::kCsEarly:
      AddChalkLines(c, site);
      AddSprayMarks(c, 2.0);
      AddFormworkTraces(c, site);
      AddAnchors(c, 1.5);
      AddCables(c, 0.6, 0.6);
      AddMaterialStacks(c, 0.6, false);
      break;
  }
}

}  // namespace internal

std::vector<DetailCount> CountDetails(const Scene& scene) {
  std::map<std::string, std::pair<SemanticClass, std::set<std::uint32_t>>> kinds;
  const std::string prefix = kDetailMeshPrefix;
  for (const Mesh& m : scene.meshes) {
    if (m.name.compare(0, prefix.size(), prefix) != 0) continue;
    auto& [semantic, instances] = kinds[m.name.substr(prefix.size())];
    semantic = m.label.semantic;
    instances.insert(m.label.instance);
  }
  std::vector<DetailCount> counts;
  for (const auto& [kind, entry] : kinds) counts.push_back({kind, entry.first, entry.second.size()});
  return counts;
}

}  // namespace bimslam::scenes
