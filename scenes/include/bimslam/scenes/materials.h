// The site's materials, with procedural textures generated deterministically from a seed.
// Texture density is physical: each texture has a texel size in metres, so a wall 3 m wide
// shows the same number of masonry blocks at any image resolution. The set spans the feature
// density a feature-based SLAM meets: from nearly textureless gypsum and paint to busy masonry,
// formwork and tiles.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bimslam/scenes/scene.h"

namespace bimslam::scenes {

enum class MaterialKind {
  kBareConcrete,
  kGypsumBoard,
  kMasonry,
  kPaint,
  kFormworkPlywood,
  kScreed,
  kTiles,
  kMetal,    // studs, scaffold tubes, ducts, cable trays
  kWood,     // furniture, pallets
  kPlastic,  // buckets, sockets, signs
  kPrint,    // posters and signs: busy printed patterns
  kGlass,    // windows: specular, transparent to depth
  // Surface details (details.h):
  kFitting,      // white plastic of sockets, switches, boxes
  kDocument,     // printed paper: notices, room signs, labels
  kRadiator,     // white enamel panel with vertical channels
  kSignalRed,    // extinguishers and safety signs
  kChalk,        // snapped chalk lines
  kSprayPaint,   // sprayed site markings
  kTape,         // adhesive tape
  kScuff,        // rub and scuff marks on paint
  kCork,         // notice boards
  kRubber,       // black cable sheaths, plugs, open tie holes
  kCeilingTile,  // suspended ceilings of finished offices: fissured mineral tiles in a T-bar grid
};
inline constexpr int kMaterialKindCount = 23;

const char* ToString(MaterialKind kind);

// Texture variants per material (Material::textures): a stretch of surface of k repeat cells
// copies another only with probability (1 / kTextureVariants)^k.
inline constexpr int kTextureVariants = 8;  // a power of two (TextureCellHash)

// A hash of the repeat cell [cell_u, cell_u + 1) x [cell_v, cell_v + 1) of uv, the same wherever
// the cell is seen from; the cell's texture is Material::textures[hash & (textures.size() - 1)].
// Integer arithmetic only, so that a renderer's loop over pixels vectorises.
inline std::uint32_t TextureCellHash(std::int32_t cell_u, std::int32_t cell_v) {
  std::uint32_t h = static_cast<std::uint32_t>(cell_u) * 0x9e3779b1u ^ static_cast<std::uint32_t>(cell_v) * 0x85ebca77u;
  h = (h ^ (h >> 16)) * 0x7feb352du;  // C. Wellons's "lowbias32" finaliser (hash-prospector)
  h = (h ^ (h >> 15)) * 0x846ca68bu;
  return h ^ (h >> 16);
}

// A material of the given kind, its textures drawn from `seed` (same seed, same pixels).
Material MakeMaterial(MaterialKind kind, std::uint64_t seed);

}  // namespace bimslam::scenes
