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

// A material of the given kind, its texture drawn from `seed` (same seed, same pixels).
Material MakeMaterial(MaterialKind kind, std::uint64_t seed);

}  // namespace bimslam::scenes
