// Internal: what the clutter and the surface details share while a scene is assembled: new
// labelled meshes, free stretches in front of wall faces, and item counts per length of wall.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "bimslam/bim/model.h"
#include "bimslam/core/random.h"
#include "bimslam/scenes/details.h"
#include "bimslam/scenes/materials.h"
#include "bimslam/scenes/scene.h"
#include "mesh_builder.h"

namespace bimslam::scenes::internal {

using V3 = Eigen::Vector3d;

class SceneAssembler {
 public:
  SceneAssembler(Scene* scene) : scene_(scene) {}

  // A mesh with a label and material; returns a builder for its triangles.
  MeshBuilder NewMesh(const std::string& name, MaterialKind material, const SurfaceLabel& label) {
    Mesh mesh;
    mesh.name = name;
    mesh.material = static_cast<std::uint32_t>(material);
    mesh.label = label;
    scene_->meshes.push_back(std::move(mesh));
    const Material& m = scene_->materials[static_cast<size_t>(material)];
    return MeshBuilder(&scene_->meshes, scene_->meshes.size() - 1, m.texel_size_m * m.textures.front().width());
  }

  std::uint32_t NextInstance() { return next_instance_++; }

 private:
  Scene* scene_;
  std::uint32_t next_instance_ = 1;
};

// A place in front of a wall face for an item: the item's frame has x along the wall, y out of
// the face into the room, z up, origin on the face at the item's left end, floor level.
struct Anchor {
  V3 origin, x, y;
  double length, depth;  // what the item may occupy
  bool corridor;
};

class ClutterPlacer {
 public:
  ClutterPlacer(const Scene& scene, const std::vector<bim::Wall>& built, const std::vector<bool>& standing, Rng& rng)
      : scene_(scene), built_(built), standing_(standing), rng_(&rng) {
    for (size_t i = 0; i < built.size(); ++i) {
      if (!standing[i]) continue;
      for (int side : {-1, 1}) {
        if (FaceIsIndoor(built[i], side)) faces_.push_back({i, side});
      }
    }
  }

  // A random free stretch of `length` in front of an indoor face, clear of openings and wall
  // ends; nullopt when none was found in a few tries.
  // Items at different heights (on the floor, on the wall, under the slab) may overlap in plan:
  // each layer keeps its own record of used stretches.
  // Fixtures (sockets, boxes) and flat marks have layers of their own: a socket may sit behind a
  // desk and a scuff under a poster's edge.
  enum Layer { kFloorLayer = 0, kWallLayer = 1, kCeilingLayer = 2, kFixtureLayer = 3, kMarkLayer = 4 };
  std::optional<Anchor> Find(double length, double depth, Layer layer = kFloorLayer) {
    for (int attempt = 0; attempt < 30 && !faces_.empty(); ++attempt) {
      const auto [index, side] = faces_[UniformIndex(*rng_, faces_.size())];
      const bim::Wall& w = built_[index];
      const double L = w.length();
      const double end_clearance = 0.45;  // a perpendicular wall may join here
      if (L < length + 2 * end_clearance) continue;
      const double a0 = UniformReal(*rng_, end_clearance, L - end_clearance - length);
      const double a1 = a0 + length;
      bool clear = true;
      for (const bim::Opening& o : w.openings) {
        const double keep = o.kind == bim::OpeningKind::kDoor || o.sill < 0.05 ? 0.6 : 0.1;
        clear = clear && (a1 < o.offset - keep || a0 > o.offset + o.width + keep);
      }
      auto& used = used_[{index, side, layer}];
      for (const auto& [u0, u1] : used) clear = clear && (a1 < u0 - 0.1 || a0 > u1 + 0.1);
      if (!clear) continue;
      const bool corridor = InCorridor(w, side, 0.5 * (a0 + a1));
      if (corridor && depth > 0.3) continue;  // keep corridors walkable
      used.emplace_back(a0, a1);
      // On face -1 the item's x runs the other way, so that y = x-axis x z points out.
      const V3 out = side * w.normal;
      const V3 along = side > 0 ? w.direction() : V3(-w.direction());
      const double start = side > 0 ? a0 : a1;
      const V3 origin = w.start + start * w.direction() + 0.5 * w.thickness * out;
      return Anchor{origin, along, out, length, depth, corridor};
    }
    return std::nullopt;
  }

  // Later draws come from `rng` (the details have their own stream; the record of used
  // stretches stays shared, so details and clutter do not overlap).
  void UseRng(Rng& rng) { rng_ = &rng; }

  // Marks a stretch of a face as used, as Find does for what it returns.
  void Reserve(const bim::Wall* wall, int side, Layer layer, double a0, double a1) {
    used_[{static_cast<size_t>(wall - built_.data()), side, layer}].emplace_back(a0, a1);
  }

  // Is the indoor side `side` of this wall in a corridor at `along`?
  bool CorridorAt(const bim::Wall* wall, int side, double along) const { return InCorridor(*wall, side, along); }

  // Stretches of every indoor face free of openings (skirting runs along these).
  std::vector<std::pair<const bim::Wall*, int>> IndoorFaces() const {
    std::vector<std::pair<const bim::Wall*, int>> result;
    for (const auto& [index, side] : faces_) result.emplace_back(&built_[index], side);
    return result;
  }

 private:
  bool InSpaces(const Eigen::Vector2d& p, bool* corridor) const {
    for (const Space& s : scene_.spaces) {
      if (s.Contains(p)) {
        if (corridor) *corridor = s.corridor;
        return true;
      }
    }
    return false;
  }
  bool FaceIsIndoor(const bim::Wall& w, int side) const {
    if (scene_.spaces.empty()) return true;
    return InSpaces((w.face_centroid(side) + 0.3 * side * w.normal).head<2>(), nullptr);
  }
  bool InCorridor(const bim::Wall& w, int side, double along) const {
    bool corridor = false;
    const V3 p = w.start + along * w.direction() + (0.5 * w.thickness + 0.3) * side * w.normal;
    InSpaces(p.head<2>(), &corridor);
    return corridor;
  }

  const Scene& scene_;
  const std::vector<bim::Wall>& built_;
  const std::vector<bool>& standing_;
  Rng* rng_;
  std::vector<std::pair<size_t, int>> faces_;
  std::map<std::tuple<size_t, int, int>, std::vector<std::pair<double, double>>> used_;
};

// Point in an anchor's frame.
inline V3 At(const Anchor& a, double x, double y, double z) { return a.origin + x * a.x + y * a.y + z * V3::UnitZ(); }

inline void AddBoxAt(MeshBuilder& b, const Anchor& a, double x0, double y0, double z0, double sx, double sy,
                     double sz) {
  b.Parallelepiped(At(a, x0, y0, z0), sx * a.x, sy * a.y, sz * V3::UnitZ());
}

struct ClutterContext {
  SceneAssembler& out;
  ClutterPlacer& placer;
  Rng& rng;
  double ceiling;
  double density;
  double wall_length;  // total indoor face length, for item counts
};

inline SurfaceLabel ItemLabel(ClutterContext& c, SemanticClass semantic) {
  return {semantic, c.out.NextInstance(), -1, 0};
}

// A further part of an item, counted as a detail of `kind` (`scene info`), with its label.
inline MeshBuilder MorePart(ClutterContext& c, const std::string& kind, MaterialKind material,
                            const SurfaceLabel& label) {
  return c.out.NewMesh(kDetailMeshPrefix + kind, material, label);
}

inline int Count(ClutterContext& c, double per_10m) {
  const double expected = c.density * per_10m * c.wall_length / 10.0;
  const int whole = static_cast<int>(std::floor(expected));
  return whole + (UniformUnit(c.rng) < expected - whole ? 1 : 0);
}

// The walls as built, for the details that follow doors, windows and wall finishes.
struct DetailSite {
  const std::vector<bim::Wall>& built;             // one per plan wall (moved as built)
  const std::vector<WallBuild>& builds;            // how each stands
  const std::vector<MaterialKind>& wall_material;  // the finish of each standing slab
  Stage stage;
};

// Adds the stage's surface details (details.h) through the placer, sharing its record of used
// stretches with the clutter; draws only from c.rng.
void AddSurfaceDetails(ClutterContext& c, const DetailSite& site);

}  // namespace bimslam::scenes::internal
