// Top-down plan of a BIM's walls: footprints, ids, openings, a scale bar and the axes; the
// picture a site engineer reads to name the two walls for the initial alignment.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "bimslam/bim/model.h"

namespace bimslam::bim {

// A path drawn over the plan (trajectories): points in the BIM frame (x, y), colour as RGB.
struct PlanPath {
  std::vector<Eigen::Vector2d> points;
  std::array<std::uint8_t, 3> rgb{0, 0, 0};
  std::string label;
};

// A segment marked on the plan (a wall as seen, a wall not found), with a short text at its
// middle; marks with the same legend share one legend entry.
struct PlanMark {
  Eigen::Vector2d a = Eigen::Vector2d::Zero(), b = Eigen::Vector2d::Zero();
  std::array<std::uint8_t, 3> rgb{0, 0, 0};
  std::string text, legend;
};

struct PlanOptions {
  int max_size_px = 1600;  // longer side of the drawing area, excluding margins
  int margin_px = 60;
  bool show_ids = true;
  std::string title;            // drawn at the top; empty: the model's source file name
  std::vector<PlanPath> paths;  // drawn over the walls, with a legend
  std::vector<PlanMark> marks;  // drawn over the walls and paths (PNG)
  std::vector<std::string> Validate() const;
};

// SVG text of the plan.
std::string PlanSvg(const Model& model, const PlanOptions& options = {});
// Writes the plan as PNG or SVG, chosen by the extension; atomically. Throws InputError for an
// unknown extension or an unwritable path.
void WritePlan(const Model& model, const std::string& path, const PlanOptions& options = {});

}  // namespace bimslam::bim
