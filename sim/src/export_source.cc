#include "bimslam/sim/export_source.h"

#include <yaml-cpp/yaml.h>

#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"
#include "bimslam/core/trajectory_io.h"

namespace bimslam::sim {
namespace {

int LineOf(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

template <typename T>
T Field(const YAML::Node& map, const char* key, const std::string& section, const std::string& path) {
  const std::string name = section.empty() ? key : section + "." + key;
  const YAML::Node node = map[key];
  if (!node) throw InputError(path, "missing", LineOf(map), name);
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw InputError(path, "must be a number", LineOf(node), name);
  }
}

}  // namespace

ExportCalibration ReadExportCalibration(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::Load(ReadFileBytes(path));
  } catch (const YAML::Exception& e) {
    throw InputError(path, "invalid YAML: " + e.msg, e.mark.line + 1);
  }
  if (!root.IsMap()) throw InputError(path, "must be a YAML mapping (as `bimslam sim export` writes it)");
  const YAML::Node colour = root["colour"];
  if (!colour || !colour.IsMap()) throw InputError(path, "missing or not a mapping", LineOf(root), "colour");
  ExportCalibration c;
  c.colour =
      CameraModel::Pinhole(Field<int>(colour, "width", "colour", path), Field<int>(colour, "height", "colour", path),
                           Field<double>(colour, "fx", "colour", path), Field<double>(colour, "fy", "colour", path),
                           Field<double>(colour, "cx", "colour", path), Field<double>(colour, "cy", "colour", path));
  if (c.colour.width <= 0 || c.colour.height <= 0 || !(c.colour.fx > 0.0) || !(c.colour.fy > 0.0)) {
    throw InputError(path, "needs a positive size and focal length", LineOf(colour), "colour");
  }
  c.depth_factor = Field<double>(root, "depth_factor", "", path);
  if (!(c.depth_factor > 0.0)) throw InputError(path, "must be positive", LineOf(root["depth_factor"]), "depth_factor");
  if (root["disparity_sigma_px"]) {
    const YAML::Node imager = root["depth_imager"];
    if (!imager || !imager.IsMap()) throw InputError(path, "missing or not a mapping", LineOf(root), "depth_imager");
    const double sigma = Field<double>(root, "disparity_sigma_px", "", path);
    const double fx = Field<double>(imager, "fx", "depth_imager", path);
    const double baseline = Field<double>(root, "baseline_m", "", path);
    if (!(sigma > 0.0) || !(fx > 0.0) || !(baseline > 0.0)) {
      throw InputError(path, "disparity_sigma_px, depth_imager.fx and baseline_m must be positive", LineOf(root),
                       "disparity_sigma_px");
    }
    c.depth_noise_at_1m = sigma / (fx * baseline);
  }
  return c;
}

std::vector<ImuSample> ReadExportImu(const std::string& path) {
  std::istringstream in(ReadFileBytes(path));
  std::vector<ImuSample> samples;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    std::istringstream fields(line);
    std::vector<std::string> tokens;
    for (std::string token; fields >> token;) tokens.push_back(token);
    ImuSample s;
    double values[6];
    bool ok = tokens.size() == 7 && ParseSecondsToNs(tokens[0], &s.t_ns);
    for (size_t i = 0; ok && i < 6; ++i) {
      char* end = nullptr;
      values[i] = std::strtod(tokens[i + 1].c_str(), &end);
      ok = end && *end == '\0';
    }
    if (!ok) throw InputError(path, "expected 'timestamp gx gy gz ax ay az'", number);
    s.gyro = Eigen::Vector3d(values[0], values[1], values[2]);
    s.accel = Eigen::Vector3d(values[3], values[4], values[5]);
    if (!s.gyro.allFinite() || !s.accel.allFinite()) throw InputError(path, "a sample that is not finite", number);
    if (!samples.empty() && s.t_ns <= samples.back().t_ns) {
      throw InputError(path, "timestamps out of order (each must follow the one before)", number);
    }
    samples.push_back(s);
  }
  return samples;
}

ExportSource::ExportSource(const std::string& folder)
    : calibration_(ReadExportCalibration((std::filesystem::path(folder) / "calibration.yaml").string())),
      frames_(std::make_unique<TumSource>(folder, calibration_.colour, calibration_.depth_factor, 0.02,
                                          calibration_.depth_noise_at_1m)) {
  const std::filesystem::path imu = std::filesystem::path(folder) / "imu.txt";
  if (std::filesystem::exists(imu)) imu_ = ReadExportImu(imu.string());
}

std::optional<SourceFrame> ExportSource::Next() {
  std::optional<SourceFrame> f = frames_->Next();
  if (!f) return f;
  for (; imu_next_ < imu_.size() && imu_[imu_next_].t_ns <= f->frame.t_ns; ++imu_next_) {
    f->frame.imu.push_back(imu_[imu_next_]);
  }
  return f;
}

}  // namespace bimslam::sim
