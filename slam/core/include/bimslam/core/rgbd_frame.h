// What an RGB-D camera delivers to the SLAM core at one instant.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bimslam/core/image.h"
#include "bimslam/core/imu_sample.h"

namespace bimslam {

// Semantic classes of the pixel labels (simulation ground truth, or a segmenter's output).
enum class SemanticClass : std::uint8_t {
  kUnknown = 0,
  kWall = 1,
  kFloor = 2,
  kCeiling = 3,
  kDoor = 4,
  kWindow = 5,
  kColumn = 6,
  kClutter = 7,    // anything loose: debris, buckets, pallets, boxes
  kFurniture = 8,  // desks, chairs, shelves, cabinets
  kScaffold = 9,
  kPipe = 10,        // pipes, ducts and cable trays of the building services
  kFixture = 11,     // on-wall items: skirting, posters, signs, sockets, switches, radiators
  kBoardStack = 12,  // drywall and board stacks, panels leaning on walls
  kStud = 13,        // metal studs of unfinished partitions
  kMark = 14,        // flat marks on a surface: chalk lines, tape, spray paint, scuffs, tie holes
};
inline constexpr int kSemanticClassCount = 15;

const char* ToString(SemanticClass c);
// False for an unknown name.
bool ParseSemanticClass(const std::string& text, SemanticClass* c);

// Per-pixel labels. wall_index indexes the walls of the bim::Model the scene was built from
// (-1: not a wall); wall_face is +1 or -1 for the wall face seen (0: none).
struct PixelLabels {
  Image<SemanticClass> semantic;
  Image<std::uint32_t> instance;
  Image<std::int32_t> wall_index;
  Image<std::int8_t> wall_face;
};

struct RgbdFrame {
  std::int64_t t_ns = 0;
  Image<Rgb8> colour;
  // Metres along the optical axis, registered to the colour camera; NaN where invalid.
  Image<float> depth;
  std::optional<PixelLabels> labels;
  // Inertial samples since the previous frame (after its t_ns, up to this one's), in the colour
  // camera's axes; empty for a camera without an IMU.
  std::vector<ImuSample> imu;
};

}  // namespace bimslam
