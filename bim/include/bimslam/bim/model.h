// The as-planned building: walls, storeys and where they came from.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "bimslam/bim/wall.h"

namespace bimslam::bim {

struct Storey {
  std::string id;  // IFC GlobalId of the IfcBuildingStorey, or the name used in CSV/JSON
  std::string name;
  double elevation = 0.0;  // m
};

// A wall entity of the source that is not in the model, and why.
struct SkippedElement {
  std::string id;
  std::string type;  // e.g. IfcWall
  std::string reason;
};

// What bim::Omit and bim::Deviate did to one wall of the model they were given: the truth an
// evaluation needs when the perturbed model is the prior handed to the SLAM core.
struct WallPerturbation {
  std::string id;
  bool omitted = false;
  double offset = 0.0;  // m, along the wall's original normal
  double angle = 0.0;   // rad, about the vertical axis through the (shifted) centroid, CCW
};

struct Model {
  std::string source;  // the file it was loaded from
  std::string schema;  // IFC2X3, IFC4, ivs-graphs-csv, bimslam-json-1
  std::string units;   // the source's length unit, e.g. "mm"; the model itself is always metres
  std::vector<Wall> walls;
  std::vector<Storey> storeys;
  std::vector<SkippedElement> skipped;
  std::vector<WallPerturbation> perturbation;  // empty for an unperturbed model

  const Wall* FindWall(const std::string& id) const;
  std::optional<size_t> WallIndex(const std::string& id) const;
  const Storey* FindStorey(const std::string& id) const;
  // Axis-aligned box around every wall's solid (empty box when there are no walls).
  Eigen::AlignedBox3d BoundingBox() const;
  // The id of the storey named by id or name, also accepting storey ids that only walls carry
  // (CSV and JSON models); nullopt when there is none.
  std::optional<std::string> ResolveStorey(const std::string& id_or_name) const;
  // A copy holding only the walls of one storey (all storeys when id is empty).
  Model OnlyStorey(const std::string& storey_id) const;

  // Every problem: per-wall invariants and duplicate ids.
  std::vector<std::string> Validate() const;
};

}  // namespace bimslam::bim
