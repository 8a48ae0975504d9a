// Reading and writing BIM models. Every loader returns metres in a z-up frame and throws
// LoadError (file, line or key, and what is wrong) on bad input; writers are atomic.
//
// Formats:
//  - IFC (STEP physical file, IFC2X3 or IFC4), through IFC++. Walls are fitted from the
//    converted body mesh; walls that are not straight vertical slabs are listed in
//    Model::skipped with the reason.
//  - ivS-Graphs CSV: header TAG,X-min,Y-min,Z-min,X-nor,Y-nor,Length,thickness, one wall per
//    row (see bim/README.md for how the columns map onto a wall).
//  - bimslam JSON (schema documented in bim/README.md, "format": "bimslam-bim", "version": 1);
//    writing then reading is lossless.
#pragma once

#include <iosfwd>
#include <string>

#include "bimslam/bim/model.h"
#include "bimslam/core/input_error.h"

namespace bimslam::bim {

class LoadError : public InputError {
 public:
  using InputError::InputError;
};

// Picks the format from the extension (.ifc, .csv, .json; case-insensitive).
Model LoadModel(const std::string& path);

Model LoadIfc(const std::string& path);
Model ParseIfc(const std::string& bytes, const std::string& source_name);

Model LoadCsv(const std::string& path);
Model ParseCsv(std::istream& in, const std::string& source_name);
void SaveCsv(const std::string& path, const Model& model);

Model LoadJson(const std::string& path);
Model ParseJson(const std::string& text, const std::string& source_name);
std::string ToJson(const Model& model);
void SaveJson(const std::string& path, const Model& model);

}  // namespace bimslam::bim
