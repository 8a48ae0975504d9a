#include <algorithm>
#include <cctype>
#include <filesystem>

#include "bimslam/bim/io.h"

namespace bimslam::bim {

Model LoadModel(const std::string& path) {
  std::string extension = std::filesystem::path(path).extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (extension == ".ifc") return LoadIfc(path);
  if (extension == ".csv") return LoadCsv(path);
  if (extension == ".json") return LoadJson(path);
  throw LoadError(path, "unknown BIM format '" + extension + "' (expected .ifc, .csv or .json)");
}

}  // namespace bimslam::bim
