// An as-built scene: the triangles an RGB-D camera would see on site, each labelled with what it
// is and, for wall surfaces, which BIM wall and face it realises; materials with procedural
// textures and depth-sensor properties; lights; and the record of how each BIM wall was built.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "bimslam/bim/model.h"
#include "bimslam/core/image.h"
#include "bimslam/core/rgbd_frame.h"

namespace bimslam::scenes {

enum class Stage { kFinished, kCsEarly, kCsMid, kCsFurn };
const char* ToString(Stage stage);
bool ParseStage(const std::string& text, Stage* stage);

struct Material {
  std::string name;  // e.g. "bare-concrete"
  // Albedo, tiled over surfaces: 2^k square variants of one layout (joints, grids, studs in the
  // same places), each repeat cell of a surface (a unit square of uv) taking one by
  // TextureCellHash. One texture repeated would make every stretch of wall a copy of the next,
  // one repeat (about a metre) along: a look-alike for place recognition that no real surface
  // offers.
  std::vector<Image<Rgb8>> textures;
  double texel_size_m = 0.005;  // edge of one texel on the surface: physical texture density
  double ir_reflectance = 0.6;  // at the D435i's 850 nm projector/emitter, 0..1
  double specularity = 0.05;    // 0 matte .. 1 mirror; high values drop stereo depth
};

// What keeps a material's textures from being sampled as TextureCellHash selects them (a power
// of two of them, at least one, all square and of one size), or empty when nothing does.
std::string TexturesProblem(const Material& m);

// What a group of triangles is. face: +1 (A, the side the BIM wall's normal points to),
// -1 (B), 0 (not a wall face: ends, top, reveals, or not a wall at all).
struct SurfaceLabel {
  SemanticClass semantic = SemanticClass::kUnknown;
  std::uint32_t instance = 0;    // one physical object (a wall, a desk, a pipe run)
  std::int32_t wall_index = -1;  // index into Scene::plan.walls, -1 when not a BIM wall
  std::int8_t face = 0;
  bool operator==(const SurfaceLabel& o) const {
    return semantic == o.semantic && instance == o.instance && wall_index == o.wall_index && face == o.face;
  }
};

// Triangles of one material and one label, flat-shaded (vertices are not shared between faces
// of different orientation). uv is in texture repeats: metres / (texel size * texture size).
struct Mesh {
  std::string name;
  std::uint32_t material = 0;
  SurfaceLabel label;
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;
  std::vector<Eigen::Vector2f> uvs;
  std::vector<std::array<std::uint32_t, 3>> triangles;

  double Area() const;
};

struct Light {
  enum class Kind { kPoint, kSpot, kDirectional };
  Kind kind = Kind::kPoint;
  std::string name;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = -Eigen::Vector3d::UnitZ();  // for spot and directional lights
  Eigen::Vector3d colour = Eigen::Vector3d::Ones();       // linear RGB, 0..1
  double intensity = 1.0;                                 // candela for point/spot, lux for directional (glTF's units)
};

// How one BIM wall stands on site.
struct WallBuild {
  enum class State { kAsPlanned, kDeviated, kPartial, kMissing };
  std::string bim_id;
  State state = State::kAsPlanned;
  double offset_m = 0.0;               // along the planned normal
  double angle_rad = 0.0;              // about the vertical through the planned centroid, CCW
  double built_length_fraction = 1.0;  // partial walls: how much of the length stands
  double built_height_fraction = 1.0;  // and how high
  bool studs_only = false;             // cs-mid: a partition that is only its metal studs so far
};
const char* ToString(WallBuild::State state);

struct Space {
  std::string name;
  bool corridor = false;
  Eigen::Vector2d min = Eigen::Vector2d::Zero();  // axis-aligned extent inside the walls
  Eigen::Vector2d max = Eigen::Vector2d::Zero();
  double Area() const { return (max - min).prod(); }
  bool Contains(const Eigen::Vector2d& p) const {
    return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
  }
};

struct Scene {
  bim::Model plan;  // the as-planned walls the scene was built from
  Stage stage = Stage::kFinished;
  std::uint64_t seed = 0;
  std::vector<Material> materials;
  std::vector<Mesh> meshes;
  std::vector<Light> lights;
  std::vector<WallBuild> walls;  // one per plan wall, same order
  std::vector<Space> spaces;     // empty when the plan came without a space layout

  size_t TriangleCount() const;
  double FloorArea() const;  // m2 inside the box of the plan walls' centre lines
};

}  // namespace bimslam::scenes
