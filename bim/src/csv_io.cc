// The ivS-Graphs wall list: TAG,X-min,Y-min,Z-min,X-nor,Y-nor,Length,thickness.
//
// (X-min, Y-min) is the minimum corner of the axis-aligned bounding box of the wall's footprint
// (the rectangle of the centre line widened by thickness/2 to both sides), Z-min its base
// elevation, (X-nor, Y-nor) the horizontal wall normal, Length the centre-line length. The
// centre line runs along d = (n_y, -n_x), so that the normal is z x d, as everywhere in bimslam.
// The format has no height: an optional `Height` column (bimslam's extension, written by
// SaveCsv) gives it, otherwise kDefaultCsvWallHeight is used. Optional `Name` and `Storey`
// columns may follow too.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <istream>
#include <map>
#include <ostream>
#include <sstream>

#include "bimslam/bim/io.h"
#include "bimslam/core/atomic_file.h"

namespace bimslam::bim {
namespace {

constexpr double kDefaultCsvWallHeight = 3.0;  // m, a typical storey's clear height
constexpr const char* kRequired[] = {"TAG", "X-min", "Y-min", "Z-min", "X-nor", "Y-nor", "Length", "thickness"};
constexpr const char* kOptional[] = {"Height", "Name", "Storey"};

std::string Trim(const std::string& text) {
  const size_t a = text.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  const size_t b = text.find_last_not_of(" \t\r\n");
  return text.substr(a, b - a + 1);
}

std::string Lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

std::vector<std::string> SplitCells(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream stream(line);
  for (std::string cell; std::getline(stream, cell, ',');) cells.push_back(Trim(cell));
  if (!line.empty() && line.back() == ',') cells.push_back("");
  return cells;
}

// Where a wall's footprint box has its minimum corner, relative to the centre-line start.
Eigen::Vector2d MinCornerOffset(const Eigen::Vector2d& n, double length, double thickness) {
  const Eigen::Vector2d d(n.y(), -n.x());
  return {std::min(0.0, length * d.x()) - 0.5 * thickness * std::abs(n.x()),
          std::min(0.0, length * d.y()) - 0.5 * thickness * std::abs(n.y())};
}

class CsvReader {
 public:
  explicit CsvReader(std::string source) : source_(std::move(source)) {}

  Model Read(std::istream& in) {
    Model model;
    model.source = source_;
    model.schema = "ivs-graphs-csv";
    model.units = "m";
    std::string line;
    bool have_header = false;
    while (std::getline(in, line)) {
      ++line_number_;
      if (Trim(line).empty()) continue;
      if (!have_header) {
        ReadHeader(line);
        have_header = true;
        continue;
      }
      model.walls.push_back(ReadRow(line));
    }
    if (!have_header) throw LoadError(source_, "empty file: no CSV header");
    return model;
  }

 private:
  void ReadHeader(const std::string& line) {
    const std::vector<std::string> cells = SplitCells(line);
    for (size_t i = 0; i < std::size(kRequired); ++i) {
      if (i >= cells.size()) {
        throw LoadError(source_,
                        std::string("missing column '") + kRequired[i] +
                            "' (header must be TAG,X-min,Y-min,Z-min,X-nor,Y-nor,"
                            "Length,thickness)",
                        line_number_);
      }
      if (Lower(cells[i]) != Lower(kRequired[i])) {
        throw LoadError(source_,
                        "column " + std::to_string(i + 1) + " is '" + cells[i] + "', expected '" + kRequired[i] + "'",
                        line_number_);
      }
    }
    for (size_t i = std::size(kRequired); i < cells.size(); ++i) {
      bool known = false;
      for (const char* name : kOptional) {
        if (Lower(cells[i]) == Lower(name)) {
          optional_columns_[name] = i;
          known = true;
        }
      }
      if (!known) {
        throw LoadError(source_,
                        "unknown column '" + cells[i] +
                            "' (optional columns: Height, "
                            "Name, Storey)",
                        line_number_);
      }
    }
    columns_ = cells.size();
  }

  double Number(const std::vector<std::string>& cells, size_t column, const char* name) const {
    const std::string& text = cells[column];
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || !std::isfinite(value)) {
      throw LoadError(source_, std::string("column '") + name + "': '" + text + "' is not a finite number",
                      line_number_);
    }
    return value;
  }

  Wall ReadRow(const std::string& line) {
    const std::vector<std::string> cells = SplitCells(line);
    if (cells.size() != columns_) {
      throw LoadError(source_, "expected " + std::to_string(columns_) + " cells, found " + std::to_string(cells.size()),
                      line_number_);
    }
    Wall wall;
    wall.id = cells[0];
    if (wall.id.empty()) throw LoadError(source_, "empty TAG", line_number_);
    const Eigen::Vector2d min_corner(Number(cells, 1, "X-min"), Number(cells, 2, "Y-min"));
    const double base = Number(cells, 3, "Z-min");
    Eigen::Vector2d n(Number(cells, 4, "X-nor"), Number(cells, 5, "Y-nor"));
    const double length = Number(cells, 6, "Length");
    wall.thickness = Number(cells, 7, "thickness");
    if (std::abs(n.norm() - 1.0) > 1e-3) {
      throw LoadError(source_, "normal (X-nor, Y-nor) is not a unit vector", line_number_);
    }
    n.normalize();
    if (!(length > 0.0)) throw LoadError(source_, "Length must be positive", line_number_);
    if (!(wall.thickness > 0.0)) {
      throw LoadError(source_, "thickness must be positive", line_number_);
    }
    wall.height = kDefaultCsvWallHeight;
    if (const auto it = optional_columns_.find("Height"); it != optional_columns_.end()) {
      wall.height = Number(cells, it->second, "Height");
    }
    if (const auto it = optional_columns_.find("Name"); it != optional_columns_.end()) {
      wall.name = cells[it->second];
    }
    if (const auto it = optional_columns_.find("Storey"); it != optional_columns_.end()) {
      wall.storey = cells[it->second];
    }
    const Eigen::Vector2d start = min_corner - MinCornerOffset(n, length, wall.thickness);
    const Eigen::Vector2d d(n.y(), -n.x());
    wall.start = Eigen::Vector3d(start.x(), start.y(), base);
    wall.end = Eigen::Vector3d(start.x() + length * d.x(), start.y() + length * d.y(), base);
    wall.normal = Eigen::Vector3d(n.x(), n.y(), 0.0);
    return wall;
  }

  std::string source_;
  int line_number_ = 0;
  size_t columns_ = 0;
  std::map<std::string, size_t> optional_columns_;
};

void CheckCsvCell(const std::string& path, const std::string& text) {
  if (text.find_first_of(",\r\n") != std::string::npos) {
    throw LoadError(path, "cannot write '" + text + "' to CSV: it contains a comma or newline");
  }
}

}  // namespace

Model ParseCsv(std::istream& in, const std::string& source_name) {
  Model model = CsvReader(source_name).Read(in);
  const auto problems = model.Validate();
  if (!problems.empty()) throw LoadError(source_name, problems.front());
  return model;
}

Model LoadCsv(const std::string& path) {
  std::istringstream in(ReadFileBytes(path));
  return ParseCsv(in, path);
}

void SaveCsv(const std::string& path, const Model& model) {
  for (const Wall& wall : model.walls) {
    CheckCsvCell(path, wall.id);
    CheckCsvCell(path, wall.name);
    CheckCsvCell(path, wall.storey);
  }
  WriteFileAtomically(path, [&](std::ostream& out) {
    out << "TAG,X-min,Y-min,Z-min,X-nor,Y-nor,Length,thickness,Height,Name,Storey\n";
    char buffer[512];
    for (const Wall& wall : model.walls) {
      const Eigen::Vector2d n = wall.normal.head<2>();
      const Eigen::Vector2d corner = wall.start.head<2>() + MinCornerOffset(n, wall.length(), wall.thickness);
      std::snprintf(buffer, sizeof(buffer), "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", corner.x(), corner.y(),
                    wall.base_elevation(), n.x(), n.y(), wall.length(), wall.thickness, wall.height);
      out << wall.id << ',' << buffer << ',' << wall.name << ',' << wall.storey << '\n';
    }
  });
}

}  // namespace bimslam::bim
