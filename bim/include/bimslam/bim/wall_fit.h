// Wall parameters from a wall's solid, as polygons in world coordinates (metres, z up).
// Used by the IFC loader on IFC++'s converted meshes; kept separate so that it can be tested
// on hand-made solids.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "bimslam/bim/wall.h"

namespace bimslam::bim {

using Polygon3 = std::vector<Eigen::Vector3d>;

struct WallFitOptions {
  // Largest tilt of the main faces from vertical for a wall to count as vertical.
  double max_tilt_rad = 0.035;  // 2 degrees
  // Faces whose normal is within this angle of the wall normal can be main faces.
  double axis_tolerance_rad = 0.035;
  // Largest distance of a main face's vertices from the solid's extreme plane on that side.
  double face_tolerance_m = 0.005;
  // Smallest fraction of the side (length x height) each main face must cover.
  double min_face_coverage = 0.2;
};

struct WallFit {
  std::optional<Wall> wall;  // set when the solid is a straight vertical slab
  std::string reason;        // why not, otherwise
};

// Fits the centre line, thickness, base and height of a straight vertical slab. direction_hint
// (optional, horizontal) orients start -> end; without it the direction with a positive
// x (or, for walls along y, positive y) component is used. The returned wall has no id, name,
// storey or openings.
WallFit FitWall(const std::vector<Polygon3>& faces, const WallFitOptions& options = {},
                const std::optional<Eigen::Vector3d>& direction_hint = std::nullopt);

// Range [min, max] of a set of points along the wall's centre line (from its start) and in
// height (from its base), e.g. an opening's solid; nullopt when there are no points.
struct WallSpan {
  double along_min, along_max, up_min, up_max;
};
std::optional<WallSpan> SpanOnWall(const Wall& wall, const std::vector<Eigen::Vector3d>& points);

}  // namespace bimslam::bim
