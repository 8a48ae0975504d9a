// Top-down plan of a BIM's walls: footprints, ids, openings, a scale bar and the axes; the
// picture a site engineer reads to name the two walls for the initial alignment.
#pragma once

#include <string>

#include "bimslam/bim/model.h"

namespace bimslam::bim {

struct PlanOptions {
  int max_size_px = 1600;     // longer side of the drawing area, excluding margins
  int margin_px = 60;
  bool show_ids = true;
  std::string title;          // drawn at the top; empty: the model's source file name
  std::vector<std::string> Validate() const;
};

// SVG text of the plan.
std::string PlanSvg(const Model& model, const PlanOptions& options = {});
// Writes the plan as PNG or SVG, chosen by the extension; atomically. Throws InputError for an
// unknown extension or an unwritable path.
void WritePlan(const Model& model, const std::string& path, const PlanOptions& options = {});

}  // namespace bimslam::bim
