// Surface details: what real walls, floors and ceilings carry besides their finish, generated
// per construction stage. Finished rooms have door frames and architraves, skirting, sockets and
// switches, radiators under the windows, notice boards, posters and signs, extinguishers in the
// corridors, and scuffs; sites have chalk lines and sprayed layout marks, tape, anchors, cables
// and boxes, formwork joints and tie holes on cast walls, and stacked materials. Items with depth
// are geometry standing proud of the surface; flat ones are decals a millimetre off it. Each is
// its own labelled mesh (never `wall`), named "detail/KIND", so a scene read back from glTF can
// still be counted.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "bimslam/scenes/scene.h"

namespace bimslam::scenes {

inline constexpr const char* kDetailMeshPrefix = "detail/";

struct DetailCount {
  std::string kind;        // e.g. "socket", "chalk-line"
  SemanticClass semantic;  // the class its pixels carry
  size_t count = 0;        // items (instances), not meshes
};

// The scene's details per kind, sorted by kind.
std::vector<DetailCount> CountDetails(const Scene& scene);

}  // namespace bimslam::scenes
