// The report's heat maps as PNG bytes (OpenCV): a value per (row, column) grid point, coloured
// by value, the number written in each cell, missing points grey. Internal to bench/src.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace bimslam::bench {

struct HeatMap {
  std::string title, row_key, column_key, unit;
  std::vector<std::string> rows, columns;                  // the keys' values, top to bottom, left to right
  std::vector<std::vector<std::optional<double>>> values;  // [row][column]
  bool lower_is_better = true;                             // the colour scale: dark is worse
};

std::string HeatMapPng(const HeatMap& map);

}  // namespace bimslam::bench
