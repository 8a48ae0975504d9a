#include "bimslam/scenes/builder.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <tuple>

#include "bimslam/bim/perturb.h"
#include "bimslam/core/input_error.h"
#include "bimslam/core/random.h"
#include "bimslam/scenes/materials.h"
#include "mesh_builder.h"
#include "placement.h"

namespace bimslam::scenes {
namespace {

using internal::AddBoxAt;
using internal::Anchor;
using internal::At;
using internal::ClutterContext;
using internal::ClutterPlacer;
using internal::Count;
using internal::ItemLabel;
using internal::MeshBuilder;
using internal::MorePart;
using internal::SceneAssembler;
using V3 = Eigen::Vector3d;

// Independent random streams, so that e.g. more clutter leaves the deviations unchanged.
enum Stream : std::uint64_t { kBuildStream = 1, kClutterStream = 2, kMaterialStream = 3, kDetailStream = 4 };
std::uint64_t StreamSeed(std::uint64_t seed, Stream stream) {
  return Mix64(seed + 0x9e3779b97f4a7c15ull * (stream + 1));
}

struct Rect {
  double a0, a1, z0, z1;  // along the wall, and up from its base
};

// One slab of wall material between across-offsets v0 < v1 (from the centre line, along the
// normal), over [0, length] x [0, height], with rectangular holes. Faces at v1 and v0 get the
// labels `plus` and `minus`; ends, top and reveals get `edge`.
void AddSlab(SceneAssembler& out, const std::string& name, const bim::Wall& w, double length, double height, double v0,
             double v1, const std::vector<Rect>& holes, MaterialKind material, const SurfaceLabel& plus,
             const SurfaceLabel& minus, const SurfaceLabel& edge) {
  const V3 d = w.direction(), n = w.normal, up = V3::UnitZ();
  const auto P = [&](double a, double v, double z) { return w.start + a * d + v * n + z * up; };
  MeshBuilder face_plus = out.NewMesh(name + "/face+", material, plus);
  MeshBuilder face_minus = out.NewMesh(name + "/face-", material, minus);
  MeshBuilder edges = out.NewMesh(name + "/edges", material, edge);

  // Faces: vertical strips between hole edges, each strip's solid z-intervals as rectangles.
  std::vector<double> cuts = {0.0, length};
  for (const Rect& h : holes) {
    cuts.push_back(h.a0);
    cuts.push_back(h.a1);
  }
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  for (size_t i = 0; i + 1 < cuts.size(); ++i) {
    const double a0 = cuts[i], a1 = cuts[i + 1];
    if (a1 - a0 < 1e-6) continue;
    std::vector<std::pair<double, double>> blocked;
    for (const Rect& h : holes) {
      if (h.a0 <= a0 + 1e-9 && h.a1 >= a1 - 1e-9) blocked.emplace_back(h.z0, h.z1);
    }
    std::sort(blocked.begin(), blocked.end());
    double z = 0.0;
    auto emit = [&](double za, double zb) {
      if (zb - za < 1e-6) return;
      face_plus.OrientedQuad(P(a0, v1, za), P(a1, v1, za), P(a1, v1, zb), P(a0, v1, zb), n, d);
      face_minus.OrientedQuad(P(a0, v0, za), P(a1, v0, za), P(a1, v0, zb), P(a0, v0, zb), -n, d);
    };
    for (const auto& [zb0, zb1] : blocked) {
      emit(z, zb0);
      z = std::max(z, zb1);
    }
    emit(z, height);
  }
  // Reveals of every hole: jambs, head and (for windows) sill.
  for (const Rect& h : holes) {
    edges.OrientedQuad(P(h.a0, v0, h.z0), P(h.a0, v1, h.z0), P(h.a0, v1, h.z1), P(h.a0, v0, h.z1), d, n);
    edges.OrientedQuad(P(h.a1, v0, h.z0), P(h.a1, v1, h.z0), P(h.a1, v1, h.z1), P(h.a1, v0, h.z1), -d, n);
    if (h.z1 < height - 1e-6) {
      edges.OrientedQuad(P(h.a0, v0, h.z1), P(h.a1, v0, h.z1), P(h.a1, v1, h.z1), P(h.a0, v1, h.z1), -up, d);
    }
    if (h.z0 > 1e-6) {
      edges.OrientedQuad(P(h.a0, v0, h.z0), P(h.a1, v0, h.z0), P(h.a1, v1, h.z0), P(h.a0, v1, h.z0), up, d);
    }
  }
  // Ends and top (the bottom stands on the slab).
  edges.OrientedQuad(P(0, v0, 0), P(0, v1, 0), P(0, v1, height), P(0, v0, height), -d, n);
  edges.OrientedQuad(P(length, v0, 0), P(length, v1, 0), P(length, v1, height), P(length, v0, height), d, n);
  std::vector<double> top_cuts = {0.0, length};
  for (const Rect& h : holes) {
    if (h.z1 >= height - 1e-6) {
      top_cuts.push_back(h.a0);
      top_cuts.push_back(h.a1);
    }
  }
  std::sort(top_cuts.begin(), top_cuts.end());
  for (size_t i = 0; i + 1 < top_cuts.size(); i += 2) {
    const double a0 = top_cuts[i], a1 = top_cuts[i + 1];
    if (a1 - a0 > 1e-6) {
      edges.OrientedQuad(P(a0, v0, height), P(a1, v0, height), P(a1, v1, height), P(a0, v1, height), up, d);
    }
  }
}

// Metal studs at 0.6 m centres with top and bottom tracks: a partition not yet boarded.
void AddStuds(SceneAssembler& out, const std::string& name, const bim::Wall& w, double length, double height,
              const std::vector<Rect>& holes, const SurfaceLabel& label) {
  MeshBuilder studs = out.NewMesh(name + "/studs", MaterialKind::kMetal, label);
  const V3 d = w.direction(), n = w.normal, up = V3::UnitZ();
  const double depth = std::max(0.05, w.thickness - 0.025);
  const auto stud = [&](double a, double z0, double z1) {
    studs.Parallelepiped(w.start + (a - 0.025) * d - 0.5 * depth * n + z0 * up, 0.05 * d, depth * n, (z1 - z0) * up);
  };
  for (double a = 0.025; a < length; a += 0.6) {
    bool in_hole = false;
    for (const Rect& h : holes) in_hole = in_hole || (a > h.a0 - 0.03 && a < h.a1 + 0.03);
    if (!in_hole) stud(a, 0.05, height - 0.05);
  }
  stud(length - 0.025, 0.05, height - 0.05);
  for (double z : {0.0, height - 0.05}) {
    studs.Parallelepiped(w.start - 0.5 * depth * n + z * up, length * d, depth * n, 0.05 * up);
  }
}

MaterialKind WallMaterial(Stage stage, bool exterior, Rng& rng) {
  switch (stage) {
    case Stage::kFinished:
      return MaterialKind::kPaint;
    case Stage::kCsEarly:
      return exterior || UniformUnit(rng) < 0.4 ? MaterialKind::kBareConcrete : MaterialKind::kMasonry;
    case Stage::kCsMid:
      return exterior ? MaterialKind::kMasonry : MaterialKind::kGypsumBoard;
    case Stage::kCsFurn:
      return UniformUnit(rng) < 0.7 ? MaterialKind::kPaint : MaterialKind::kGypsumBoard;
  }
  return MaterialKind::kPaint;
}

// A wall is exterior when one of its faces looks out of every space (or, without spaces, it
// lies on the footprint's boundary box).
bool IsExterior(const bim::Wall& w, const std::vector<Space>& spaces, const Eigen::AlignedBox3d& box) {
  if (spaces.empty()) {
    const Eigen::Vector2d c = w.centroid().head<2>();
    const double margin = w.thickness + 0.05;
    return c.x() < box.min().x() + margin || c.x() > box.max().x() - margin || c.y() < box.min().y() + margin ||
           c.y() > box.max().y() - margin;
  }
  for (int side : {-1, 1}) {
    const Eigen::Vector2d probe = (w.face_centroid(side) + 0.3 * side * w.normal).head<2>();
    bool inside = false;
    for (const Space& s : spaces) inside = inside || s.Contains(probe);
    if (!inside) return true;
  }
  return false;
}

// --- clutter -------------------------------------------------------------------------------
// --- clutter -------------------------------------------------------------------------------

// What an office in use keeps on its furniture: books on open shelves, papers, a keyboard,
// books and a mug on desks. Real office frames get most of their keypoints from
// such things: 3 % of TUM fr2/desk's keypoints and 27 % of ICL-NUIM kt3's lie on vertical
// planes (bench/RESULTS.md), and bare boxes left the simulated offices about half the real
// keypoints per frame. The contents draw from their own rng, seeded by the item's place, so
// that the rest of the scene is drawn as without them; they carry their item's label (one
// piece of furniture with what is on it) and are counted as details by `scene info`.
Rng ContentsRng(const Anchor& a) {
  std::uint64_t h = 0xCBF29CE484222325ull;
  for (double v : {a.origin.x(), a.origin.y(), a.origin.z(), a.x.x(), a.x.y()}) {
    h = (h ^ static_cast<std::uint64_t>(std::llround(v * 1000.0))) * 0x100000001B3ull;
  }
  return Rng(h);
}

// Books standing on a board at height z from x0 to x1 along the wall, at most max_h tall and
// `depth` deep: spines of 1.5-7 cm, fronts staggered by their depths, now and then a gap.
void AddBookRow(MeshBuilder& books, const Anchor& a, double x0, double x1, double z, double max_h, double depth,
                Rng& rng) {
  for (double x = x0 + UniformReal(rng, 0.0, 0.08); x < x1 - 0.015;) {
    if (UniformUnit(rng) < 0.1) {
      x += UniformReal(rng, 0.05, 0.25);
      continue;
    }
    const double w = UniformReal(rng, 0.015, 0.07);
    if (x + w > x1) break;
    const double h = std::min(max_h, UniformReal(rng, 0.17, 0.32));
    AddBoxAt(books, a, x, 0.015, z, w, std::min(depth, UniformReal(rng, 0.14, 0.27)), h);
    x += w + UniformReal(rng, 0.0, 0.004);
  }
}

void AddDesk(ClutterContext& c, bool in_use) {
  const auto a = c.placer.Find(1.6, 0.8);
  if (!a) return;
  const SurfaceLabel label = ItemLabel(c, SemanticClass::kFurniture);
  MeshBuilder desk = c.out.NewMesh("desk", MaterialKind::kWood, label);
  AddBoxAt(desk, *a, 0.0, 0.0, 0.72, 1.6, 0.8, 0.03);
  for (double x : {0.02, 1.53}) {
    for (double y : {0.02, 0.73}) AddBoxAt(desk, *a, x, y, 0.0, 0.05, 0.05, 0.72);
  }
  MeshBuilder chair = c.out.NewMesh("chair", MaterialKind::kPlastic, ItemLabel(c, SemanticClass::kFurniture));
  const double x = UniformReal(c.rng, 0.3, 0.8);
  AddBoxAt(chair, *a, x, 0.45, 0.0, 0.45, 0.3, 0.45);   // seat block, tucked under the desk edge
  AddBoxAt(chair, *a, x, 0.72, 0.45, 0.45, 0.06, 0.5);  // back rest
  // A monitor on the desk.
  MeshBuilder screen = c.out.NewMesh("monitor", MaterialKind::kPlastic, ItemLabel(c, SemanticClass::kFurniture));
  AddBoxAt(screen, *a, x, 0.12, 0.75, 0.55, 0.04, 0.35);
  if (!in_use) return;
  Rng rng = ContentsRng(*a);
  constexpr double kTop = 0.75;
  MeshBuilder keyboard = MorePart(c, "keyboard", MaterialKind::kRubber, label);
  AddBoxAt(keyboard, *a, x + 0.05, UniformReal(rng, 0.3, 0.42), kTop, 0.45, 0.15, 0.025);
  // Papers spread beside the keyboard, and a stack of books at whichever end the monitor leaves free.
  const double free0 = x + 0.6, free1 = 1.55;
  if (free1 - free0 > 0.3) {
    MeshBuilder papers = MorePart(c, "papers", MaterialKind::kDocument, label);
    for (int k = static_cast<int>(UniformReal(rng, 1.0, 4.0)); k > 0; --k) {
      const double px = UniformReal(rng, free0, free1 - 0.21);
      AddBoxAt(papers, *a, px, UniformReal(rng, 0.3, 0.48), kTop + 0.001 * k, 0.21, 0.297, 0.002);
    }
  }
  MeshBuilder books = MorePart(c, "books", MaterialKind::kPrint, label);
  const double bx = x > 0.55 ? UniformReal(rng, 0.05, 0.2) : UniformReal(rng, 1.2, 1.35);
  double z = kTop;
  for (int k = static_cast<int>(UniformReal(rng, 1.0, 5.0)); k > 0; --k) {
    const double t = UniformReal(rng, 0.02, 0.06);
    AddBoxAt(books, *a, bx + UniformReal(rng, 0.0, 0.03), 0.05 + UniformReal(rng, 0.0, 0.03), z, 0.22, 0.3, t);
    z += t;
  }
  MeshBuilder mug = MorePart(c, "mug", MaterialKind::kPlastic, label);
  const V3 base = At(*a, x + UniformReal(rng, 0.55, 0.7), UniformReal(rng, 0.15, 0.3), kTop);
  mug.Cylinder(base, base + 0.1 * V3::UnitZ(), 0.04, 10);
}

// A shelf against a wall: a closed cabinet (new furniture, empty), or an open shelf of an office
// in use, its boards every 33-38 cm filled with books.
void AddShelf(ClutterContext& c, double height, MaterialKind material, SemanticClass semantic, bool filled = false) {
  const double width = UniformReal(c.rng, 0.8, 1.2);
  const auto a = c.placer.Find(width, 0.45);
  if (!a) return;
  const SurfaceLabel label = ItemLabel(c, semantic);
  if (!filled) {
    MeshBuilder shelf = c.out.NewMesh("cabinet", material, label);
    AddBoxAt(shelf, *a, 0.0, 0.0, 0.0, width, 0.42, height);
    return;
  }
  Rng rng = ContentsRng(*a);
  constexpr double kBoard = 0.02, kDepth = 0.3;
  MeshBuilder shelf = c.out.NewMesh("bookshelf", material, label);
  for (double x : {0.0, width - kBoard}) AddBoxAt(shelf, *a, x, 0.0, 0.0, kBoard, kDepth, height);  // sides
  AddBoxAt(shelf, *a, kBoard, 0.0, 0.0, width - 2 * kBoard, 0.01, height);                          // back
  MeshBuilder books = MorePart(c, "books", MaterialKind::kPrint, label);
  double z = 0.0;
  for (;;) {
    AddBoxAt(shelf, *a, kBoard, 0.0, z, width - 2 * kBoard, kDepth, kBoard);  // a board
    z += kBoard;
    const double gap = UniformReal(rng, 0.33, 0.38);
    if (z + gap > height - kBoard) {
      AddBoxAt(shelf, *a, kBoard, 0.0, height - kBoard, width - 2 * kBoard, kDepth, kBoard);  // top
      if (height - kBoard - z > 0.2)
        AddBookRow(books, *a, kBoard, width - kBoard, z, height - kBoard - z - 0.01, kDepth - 0.02, rng);
      break;
    }
    if (UniformUnit(rng) < 0.85) AddBookRow(books, *a, kBoard, width - kBoard, z, gap - 0.02, kDepth - 0.02, rng);
    z += gap;
  }
}

void AddServices(ClutterContext& c) {
  // Pipes, ducts and cable trays run along walls under the slab.
  for (int i = Count(c, 1.5); i > 0; --i) {
    const double length = UniformReal(c.rng, 1.0, 2.6);
    const auto a = c.placer.Find(length, 0.05, ClutterPlacer::kCeilingLayer);
    if (!a) continue;
    const double kind = UniformUnit(c.rng);
    const double z = c.ceiling - UniformReal(c.rng, 0.15, 0.45);
    if (kind < 0.45) {
      MeshBuilder pipe = c.out.NewMesh("pipe", MaterialKind::kMetal, ItemLabel(c, SemanticClass::kPipe));
      const double r = UniformReal(c.rng, 0.02, 0.08), off = UniformReal(c.rng, 0.1, 0.3);
      pipe.Cylinder(At(*a, 0.0, off, z), At(*a, length, off, z), r);
    } else if (kind < 0.75) {
      MeshBuilder duct = c.out.NewMesh("duct", MaterialKind::kMetal, ItemLabel(c, SemanticClass::kPipe));
      AddBoxAt(duct, *a, 0.0, 0.15, c.ceiling - 0.35, length, 0.4, 0.3);
    } else {
      MeshBuilder tray = c.out.NewMesh("cable-tray", MaterialKind::kMetal, ItemLabel(c, SemanticClass::kPipe));
      AddBoxAt(tray, *a, 0.0, 0.05, z, length, 0.3, 0.06);
    }
  }
}

void AddScaffold(ClutterContext& c) {
  const auto a = c.placer.Find(1.3, 0.6);
  if (!a) return;
  MeshBuilder s = c.out.NewMesh("scaffold", MaterialKind::kMetal, ItemLabel(c, SemanticClass::kScaffold));
  const double h = std::min(2.0, c.ceiling - 0.3);
  for (double x : {0.0, 1.26}) {
    for (double y : {0.05, 0.55}) s.Cylinder(At(*a, x, y, 0.0), At(*a, x, y, h), 0.024, 6);
  }
  for (double z : {0.1, 1.0, h - 0.05}) {
    for (double y : {0.05, 0.55}) s.Cylinder(At(*a, 0.0, y, z), At(*a, 1.26, y, z), 0.024, 6);
  }
  AddBoxAt(s, *a, 0.0, 0.05, h - 0.1, 1.26, 0.5, 0.04);  // platform
}

void AddPalletOrDebris(ClutterContext& c, bool pallet) {
  if (pallet) {
    const auto a = c.placer.Find(1.0, 0.6);
    if (!a) return;
    MeshBuilder p = c.out.NewMesh("pallet", MaterialKind::kWood, ItemLabel(c, SemanticClass::kClutter));
    AddBoxAt(p, *a, 0.0, 0.0, 0.0, 1.0, 0.6, 0.14);
    if (UniformUnit(c.rng) < 0.6) {  // with a load of blocks or bags
      MeshBuilder load = c.out.NewMesh("pallet-load", MaterialKind::kMasonry, ItemLabel(c, SemanticClass::kClutter));
      AddBoxAt(load, *a, 0.05, 0.05, 0.14, 0.9, 0.5, UniformReal(c.rng, 0.2, 0.7));
    }
    return;
  }
  const auto a = c.placer.Find(0.5, 0.5);
  if (!a) return;
  MeshBuilder d = c.out.NewMesh("debris", MaterialKind::kBareConcrete, ItemLabel(c, SemanticClass::kClutter));
  for (int k = 0; k < 4; ++k) {
    const double s = UniformReal(c.rng, 0.04, 0.18);
    AddBoxAt(d, *a, UniformReal(c.rng, 0.0, 0.5 - s), UniformReal(c.rng, 0.02, 0.5 - s), 0.0, s,
             s * UniformReal(c.rng, 0.5, 1.5), s * UniformReal(c.rng, 0.3, 1.0));
  }
}

void AddLeaningBoards(ClutterContext& c, bool ladder) {
  const double width = ladder ? 0.45 : 1.2;
  const double height = ladder ? std::min(2.4, c.ceiling - 0.2) : std::min(2.5, c.ceiling - 0.1);
  const double lean = UniformReal(c.rng, 0.12, 0.2);  // rad from vertical
  const auto a = c.placer.Find(width, height * std::sin(lean) + 0.1);
  if (!a) return;
  const V3 up = std::cos(lean) * V3::UnitZ() - std::sin(lean) * a->y;  // top rests on the wall
  const V3 foot = At(*a, 0.0, height * std::sin(lean) + 0.02, 0.0);
  if (ladder) {
    MeshBuilder l = c.out.NewMesh("ladder", MaterialKind::kMetal, ItemLabel(c, SemanticClass::kClutter));
    for (double x : {0.0, 0.41}) l.Parallelepiped(foot + x * a->x, 0.04 * a->x, 0.06 * a->y, height * up);
    for (double t = 0.25; t < height; t += 0.28) {
      l.Cylinder(foot + t * up + 0.04 * a->x + 0.03 * a->y, foot + t * up + 0.41 * a->x + 0.03 * a->y, 0.015, 6);
    }
    return;
  }
  MeshBuilder s = c.out.NewMesh("drywall-stack", MaterialKind::kGypsumBoard, ItemLabel(c, SemanticClass::kBoardStack));
  const double stack = UniformReal(c.rng, 0.03, 0.12);
  s.Parallelepiped(foot - stack * a->y, width * a->x, stack * a->y, height * up);
}

void AddBucket(ClutterContext& c) {
  const auto a = c.placer.Find(0.32, 0.32);
  if (!a) return;
  MeshBuilder b = c.out.NewMesh("bucket", MaterialKind::kPlastic, ItemLabel(c, SemanticClass::kClutter));
  b.Cylinder(At(*a, 0.16, 0.17, 0.0), At(*a, 0.16, 0.17, 0.35), 0.15, 12);
}

void AddPanel(ClutterContext& c) {
  // A large flat panel standing just off a wall: planar and wall-like, a segmenter's trap.
  const double width = UniformReal(c.rng, 1.0, 2.0);
  const auto a = c.placer.Find(width, 0.2);
  if (!a) return;
  MeshBuilder p = c.out.NewMesh("panel", UniformUnit(c.rng) < 0.5 ? MaterialKind::kPaint : MaterialKind::kGypsumBoard,
                                ItemLabel(c, SemanticClass::kFurniture));
  AddBoxAt(p, *a, 0.0, UniformReal(c.rng, 0.05, 0.15), 0.0, width, 0.03, std::min(2.2, c.ceiling - 0.2));
}

void AddClutter(ClutterContext& c, Stage stage) {
  switch (stage) {
    case Stage::kFinished:
      for (int i = Count(c, 1.6); i > 0; --i) AddDesk(c, true);
      for (int i = Count(c, 1.4); i > 0; --i)
        AddShelf(c, UniformReal(c.rng, 0.8, 2.0), MaterialKind::kWood, SemanticClass::kFurniture, true);
      break;
    case Stage::kCsEarly:
      AddServices(c);
      for (int i = Count(c, 0.5); i > 0; --i) AddScaffold(c);
      for (int i = Count(c, 0.8); i > 0; --i) AddPalletOrDebris(c, true);
      for (int i = Count(c, 2.0); i > 0; --i) AddPalletOrDebris(c, false);
      break;
    case Stage::kCsMid:
      AddServices(c);
      for (int i = Count(c, 0.8); i > 0; --i) AddLeaningBoards(c, false);
      for (int i = Count(c, 0.4); i > 0; --i) AddLeaningBoards(c, true);
      for (int i = Count(c, 1.0); i > 0; --i) AddBucket(c);
      for (int i = Count(c, 1.0); i > 0; --i) AddPalletOrDebris(c, false);
      break;
    case Stage::kCsFurn:
      for (int i = Count(c, 0.8); i > 0; --i) AddDesk(c, false);
      for (int i = Count(c, 0.8); i > 0; --i)
        AddShelf(c, UniformReal(c.rng, 1.6, 2.1), MaterialKind::kPaint, SemanticClass::kFurniture);
      for (int i = Count(c, 0.6); i > 0; --i) AddPanel(c);
      for (int i = Count(c, 0.4); i > 0; --i) AddBucket(c);
      break;
  }
}

std::vector<size_t> ChooseFraction(const std::vector<size_t>& candidates, double fraction, Rng& rng) {
  std::vector<size_t> pool = candidates;
  const size_t count = static_cast<size_t>(std::llround(fraction * static_cast<double>(pool.size())));
  for (size_t i = 0; i < count; ++i) std::swap(pool[i], pool[i + UniformIndex(rng, pool.size() - i)]);
  pool.resize(count);
  return pool;
}

}  // namespace

const char* ToString(Stage stage) {
  switch (stage) {
    case Stage::kFinished:
      return "finished";
    case Stage::kCsEarly:
      return "cs-early";
    case Stage::kCsMid:
      return "cs-mid";
    case Stage::kCsFurn:
      return "cs-furn";
  }
  return "finished";
}

bool ParseStage(const std::string& text, Stage* stage) {
  for (Stage s : {Stage::kFinished, Stage::kCsEarly, Stage::kCsMid, Stage::kCsFurn}) {
    if (text == ToString(s)) {
      *stage = s;
      return true;
    }
  }
  return false;
}

const char* ToString(WallBuild::State state) {
  switch (state) {
    case WallBuild::State::kAsPlanned:
      return "as-planned";
    case WallBuild::State::kDeviated:
      return "deviated";
    case WallBuild::State::kPartial:
      return "partial";
    case WallBuild::State::kMissing:
      return "missing";
  }
  return "as-planned";
}

std::vector<std::string> SceneOptions::Validate() const {
  std::vector<std::string> problems;
  if (!(tolerance_offset_m >= 0.0 && tolerance_offset_m <= 0.5))
    problems.push_back("tolerance_offset_m must be in [0, 0.5]");
  if (!(tolerance_angle_rad >= 0.0 && tolerance_angle_rad <= 0.5))
    problems.push_back("tolerance_angle_rad must be in [0, 0.5]");
  if (!(not_built_fraction >= 0.0 && not_built_fraction <= 1.0))
    problems.push_back("not_built_fraction must be in [0, 1]");
  if (!(partial_fraction >= 0.0 && partial_fraction <= 1.0)) problems.push_back("partial_fraction must be in [0, 1]");
  if (!(clutter_density >= 0.0 && clutter_density <= 10.0)) problems.push_back("clutter_density must be in [0, 10]");
  return problems;
}

Scene BuildScene(const bim::Model& plan, const std::vector<Space>& spaces, const SceneOptions& options) {
  const auto problems = options.Validate();
  if (!problems.empty()) throw InputError("scene options", problems.front());
  if (plan.walls.empty()) throw InputError(plan.source, "the BIM has no walls to build");
  const auto check_ids = [&](const std::vector<std::string>& ids, const char* what) {
    for (const std::string& id : ids) {
      if (!plan.FindWall(id)) throw InputError(plan.source, std::string("no wall '") + id + "' (" + what + ")");
    }
  };
  check_ids(options.not_built, "not_built");
  check_ids(options.partial, "partial");
  for (const WallDeviation& d : options.deviations) check_ids({d.id}, "deviations");

  Scene scene;
  scene.plan = plan;
  scene.stage = options.stage;
  scene.seed = options.seed;
  scene.spaces = spaces;
  for (int k = 0; k < kMaterialKindCount; ++k) {
    scene.materials.push_back(MakeMaterial(static_cast<MaterialKind>(k), StreamSeed(options.seed, kMaterialStream)));
  }

  // How each wall stands: tolerance for all, given deviations, not built, partly built.
  Rng build_rng(StreamSeed(options.seed, kBuildStream));
  const size_t n = plan.walls.size();
  scene.walls.resize(n);
  for (size_t i = 0; i < n; ++i) {
    WallBuild& b = scene.walls[i];
    b.bim_id = plan.walls[i].id;
    b.offset_m = UniformReal(build_rng, -options.tolerance_offset_m, options.tolerance_offset_m);
    b.angle_rad = UniformReal(build_rng, -options.tolerance_angle_rad, options.tolerance_angle_rad);
    b.state = b.offset_m == 0.0 && b.angle_rad == 0.0 ? WallBuild::State::kAsPlanned : WallBuild::State::kDeviated;
  }
  for (const WallDeviation& d : options.deviations) {
    WallBuild& b = scene.walls[*plan.WallIndex(d.id)];
    b.offset_m += d.offset_m;
    b.angle_rad += d.angle_rad;
    b.state = WallBuild::State::kDeviated;
  }
  std::set<size_t> missing, partial;
  for (const std::string& id : options.not_built) missing.insert(*plan.WallIndex(id));
  for (const std::string& id : options.partial) partial.insert(*plan.WallIndex(id));
  std::vector<size_t> others;
  for (size_t i = 0; i < n; ++i) {
    if (!missing.count(i) && !partial.count(i)) others.push_back(i);
  }
  for (size_t i : ChooseFraction(others, options.not_built_fraction, build_rng)) missing.insert(i);
  others.erase(std::remove_if(others.begin(), others.end(), [&](size_t i) { return missing.count(i) > 0; }),
               others.end());
  for (size_t i : ChooseFraction(others, options.partial_fraction, build_rng)) partial.insert(i);
  for (size_t i : missing) scene.walls[i].state = WallBuild::State::kMissing;
  for (size_t i : partial) {
    WallBuild& b = scene.walls[i];
    b.state = WallBuild::State::kPartial;
    if (UniformUnit(build_rng) < 0.5) {
      b.built_height_fraction = UniformReal(build_rng, 0.3, 0.7);  // masonry laid halfway up
    } else {
      b.built_length_fraction = UniformReal(build_rng, 0.3, 0.7);
    }
  }
  const Eigen::AlignedBox3d box = plan.BoundingBox();
  std::vector<bool> exterior(n);
  for (size_t i = 0; i < n; ++i) exterior[i] = IsExterior(plan.walls[i], spaces, box);
  // cs-mid: some partitions are still studs only.
  if (options.stage == Stage::kCsMid) {
    for (size_t i = 0; i < n; ++i) {
      WallBuild& b = scene.walls[i];
      if (!exterior[i] && b.state != WallBuild::State::kMissing && UniformUnit(build_rng) < 0.25) {
        b.studs_only = true;
        b.state = WallBuild::State::kPartial;
      }
    }
  }

  // Walls.
  SceneAssembler out(&scene);
  std::vector<bim::Wall> built(n);
  std::vector<bool> standing(n, false);
  std::vector<MaterialKind> wall_material(n, MaterialKind::kPaint);
  double floor_z = box.isEmpty() ? 0.0 : box.min().z();
  std::vector<double> tops;
  for (size_t i = 0; i < n; ++i) {
    const bim::Wall& planned = plan.walls[i];
    tops.push_back(planned.base_elevation() + planned.height);
    const std::uint32_t instance = out.NextInstance();
    const WallBuild& b = scene.walls[i];
    if (b.state == WallBuild::State::kMissing) continue;
    built[i] = bim::Moved(planned, b.offset_m, b.angle_rad);
    standing[i] = true;
    const double length = planned.length() * b.built_length_fraction;
    const double height = planned.height * b.built_height_fraction;
    std::vector<Rect> holes;
    for (const bim::Opening& o : planned.openings) {
      const Rect r{std::max(0.0, o.offset), std::min(length, o.offset + o.width), std::max(0.0, o.sill),
                   std::min(height, o.sill + o.height)};
      if (r.a1 - r.a0 > 0.01 && r.z1 - r.z0 > 0.01) holes.push_back(r);
    }
    const SurfaceLabel face_a{SemanticClass::kWall, instance, static_cast<std::int32_t>(i), +1};
    const SurfaceLabel face_b{SemanticClass::kWall, instance, static_cast<std::int32_t>(i), -1};
    const SurfaceLabel edge{SemanticClass::kWall, instance, static_cast<std::int32_t>(i), 0};
    const double t = planned.thickness;
    if (b.studs_only) {
      AddStuds(out, planned.id, built[i], length, height, holes,
               {SemanticClass::kStud, instance, static_cast<std::int32_t>(i), 0});
    } else {
      wall_material[i] = WallMaterial(options.stage, exterior[i], build_rng);
      AddSlab(out, planned.id, built[i], length, height, -t / 2, t / 2, holes, wall_material[i], face_a, face_b, edge);
    }
    // Glass in the windows of finished buildings.
    if (options.stage == Stage::kFinished || options.stage == Stage::kCsFurn) {
      for (const bim::Opening& o : planned.openings) {
        if (o.kind != bim::OpeningKind::kWindow || o.sill + o.height > height || o.offset + o.width > length) continue;
        MeshBuilder glass =
            out.NewMesh(o.id + "/glass", MaterialKind::kGlass, {SemanticClass::kWindow, out.NextInstance(), -1, 0});
        const bim::Wall& w = built[i];
        glass.Parallelepiped(w.start + o.offset * w.direction() - 0.005 * w.normal + o.sill * V3::UnitZ(),
                             o.width * w.direction(), 0.01 * w.normal, o.height * V3::UnitZ());
      }
    }
  }

  // Slabs: floor and ceiling over the footprint, at the storey's base and its walls' usual top.
  std::nth_element(tops.begin(), tops.begin() + tops.size() / 2, tops.end());
  const double ceiling = tops[tops.size() / 2];
  const bool finished = options.stage == Stage::kFinished || options.stage == Stage::kCsFurn;
  {
    const V3 lo(box.min().x(), box.min().y(), floor_z), hi(box.max().x(), box.max().y(), ceiling);
    MeshBuilder floor = out.NewMesh("floor", finished ? MaterialKind::kTiles : MaterialKind::kScreed,
                                    {SemanticClass::kFloor, out.NextInstance(), -1, 0});
    floor.OrientedQuad(V3(lo.x(), lo.y(), floor_z), V3(hi.x(), lo.y(), floor_z), V3(hi.x(), hi.y(), floor_z),
                       V3(lo.x(), hi.y(), floor_z), V3::UnitZ(), V3::UnitX());
    MeshBuilder ceil = out.NewMesh("ceiling", finished ? MaterialKind::kCeilingTile : MaterialKind::kBareConcrete,
                                   {SemanticClass::kCeiling, out.NextInstance(), -1, 0});
    ceil.OrientedQuad(V3(lo.x(), lo.y(), ceiling), V3(hi.x(), lo.y(), ceiling), V3(hi.x(), hi.y(), ceiling),
                      V3(lo.x(), hi.y(), ceiling), -V3::UnitZ(), V3::UnitX());
  }

  // Clutter of the stage, against the walls (the middle of every space stays walkable).
  Rng clutter_rng(StreamSeed(options.seed, kClutterStream));
  if (options.clutter_density > 0.0) {
    ClutterPlacer placer(scene, built, standing, clutter_rng);
    double indoor_length = 0.0;
    for (const auto& [w, side] : placer.IndoorFaces()) indoor_length += w->length();
    // Surface details first, from their own stream: radiators and door frames claim their
    // stretches before the furniture is placed.
    Rng detail_rng(StreamSeed(options.seed, kDetailStream));
    placer.UseRng(detail_rng);
    ClutterContext details{out, placer, detail_rng, ceiling - floor_z, options.clutter_density, indoor_length};
    internal::AddSurfaceDetails(details, {built, scene.walls, wall_material, options.stage});
    placer.UseRng(clutter_rng);
    ClutterContext context{out, placer, clutter_rng, ceiling - floor_z, options.clutter_density, indoor_length};
    AddClutter(context, options.stage);
  }

  // Lights: a ceiling fixture per space (or per ~15 m2 of footprint) and daylight.
  std::vector<Eigen::Vector2d> fixtures;
  if (!spaces.empty()) {
    for (const Space& s : spaces) fixtures.push_back(0.5 * (s.min + s.max));
  } else if (!box.isEmpty()) {
    const Eigen::Vector2d size = (box.max() - box.min()).head<2>();
    const int nx = std::max(1, static_cast<int>(std::round(size.x() / 4.0)));
    const int ny = std::max(1, static_cast<int>(std::round(size.y() / 4.0)));
    for (int ix = 0; ix < nx; ++ix) {
      for (int iy = 0; iy < ny; ++iy) {
        fixtures.push_back(box.min().head<2>() +
                           Eigen::Vector2d((ix + 0.5) * size.x() / nx, (iy + 0.5) * size.y() / ny));
      }
    }
  }
  for (size_t i = 0; i < fixtures.size(); ++i) {
    Light light;
    light.kind = Light::Kind::kPoint;
    light.name = "ceiling-" + std::to_string(i + 1);
    light.position = V3(fixtures[i].x(), fixtures[i].y(), ceiling - 0.1);
    light.colour = finished ? V3(1.0, 0.97, 0.92) : V3(1.0, 0.93, 0.8);  // site lamps are warmer
    light.intensity = finished ? 300.0 : 200.0;
    scene.lights.push_back(light);
  }
  // Groups that received no triangles (a skirting with no free wall, say) are dropped: glTF
  // accessors must not be empty.
  scene.meshes.erase(
      std::remove_if(scene.meshes.begin(), scene.meshes.end(), [](const Mesh& m) { return m.triangles.empty(); }),
      scene.meshes.end());

  Light sun;
  sun.kind = Light::Kind::kDirectional;
  sun.name = "daylight";
  sun.direction = V3(0.4, 0.3, -0.87).normalized();
  sun.intensity = 800.0;
  scene.lights.push_back(sun);
  return scene;
}

}  // namespace bimslam::scenes
