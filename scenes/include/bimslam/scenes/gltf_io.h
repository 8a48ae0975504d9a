// Scenes as glTF 2.0 binary (.glb), through tinygltf: one mesh per labelled surface group,
// materials with their textures (PNG) and depth-sensor properties in `extras`, lights as
// KHR_lights_punctual, labels in each primitive's `extras` ({"class", "instance", "bim_wall",
// "wall_index", "face": "A"|"B"|""}), and the plan, build record and spaces in the scene's
// `extras.bimslam`. Opens in Blender or any glTF viewer; LoadGlb reads it back unchanged.
#pragma once

#include <string>

#include "bimslam/scenes/scene.h"

namespace bimslam::scenes {

// Atomic: an earlier file survives a failure. Throws InputError naming the path.
void SaveGlb(const std::string& path, const Scene& scene);
std::string ToGlb(const Scene& scene);

// Throws InputError naming the path for a missing, corrupt or non-bimslam glTF file.
Scene LoadGlb(const std::string& path);

}  // namespace bimslam::scenes
