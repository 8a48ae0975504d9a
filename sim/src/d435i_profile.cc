#include "bimslam/sim/d435i_profile.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <sstream>
#include <variant>

#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"

namespace bimslam::sim {
namespace {

// One table of every YAML-settable field, used for both reading and writing, so that a field
// cannot be read from one key and written to another.
struct Field {
  const char* section;
  const char* key;
  std::variant<double*, int*, Eigen::Vector3d*> target;
};

std::vector<Field> FieldsOf(SensorProfile& p) {
  DepthImagerProfile& d = p.depth;
  ColourCameraProfile& c = p.colour;
  ImuProfile& i = p.imu;
  return {
      {"depth", "width", &d.width},
      {"depth", "height", &d.height},
      {"depth", "fx", &d.fx},
      {"depth", "fy", &d.fy},
      {"depth", "cx", &d.cx},
      {"depth", "cy", &d.cy},
      {"depth", "baseline_m", &d.baseline_m},
      {"depth", "subpixel_sigma_px", &d.subpixel_sigma_px},
      {"depth", "disparity_search_px", &d.disparity_search_px},
      {"depth", "depth_unit_m", &d.depth_unit_m},
      {"depth", "rate_hz", &d.rate_hz},
      {"depth", "dropout_start_m", &d.dropout_start_m},
      {"depth", "dropout_per_m", &d.dropout_per_m},
      {"depth", "max_range_m", &d.max_range_m},
      {"depth", "min_ir_reflectance", &d.min_ir_reflectance},
      {"depth", "max_specularity", &d.max_specularity},
      {"colour", "width", &c.width},
      {"colour", "height", &c.height},
      {"colour", "fx", &c.fx},
      {"colour", "fy", &c.fy},
      {"colour", "cx", &c.cx},
      {"colour", "cy", &c.cy},
      {"colour", "t_depth_colour", &c.t_depth_colour},
      {"colour", "rolling_shutter_s", &c.rolling_shutter_s},
      {"colour", "exposure_s", &c.exposure_s},
      {"colour", "read_noise_dn", &c.read_noise_dn},
      {"colour", "full_well_e", &c.full_well_e},
      {"imu", "rate_hz", &i.rate_hz},
      {"imu", "gyro_noise_density", &i.gyro_noise_density},
      {"imu", "accel_noise_density", &i.accel_noise_density},
      {"imu", "gyro_bias_random_walk", &i.gyro_bias_random_walk},
      {"imu", "accel_bias_random_walk", &i.accel_bias_random_walk},
      {"imu", "accel_bias_sigma", &i.accel_bias_sigma},
      {"imu", "gyro_bias_sigma", &i.gyro_bias_sigma},
  };
}

SensorProfile D435i640() {
  SensorProfile p;
  p.name = "d435i-640";
  p.depth.width = 640;
  p.depth.fx = p.depth.fy = 383.0;
  p.depth.cx = 319.5;
  return p;
}

SensorProfile D435i424() {
  // The D435i's low-bandwidth mode handheld rigs record in: depth 424x240 (the same imagers
  // binned, so twice the disparity noise in metres), colour 424x240, both at 15 Hz.
  SensorProfile p;
  p.name = "d435i-424";
  p.depth.width = 424;
  p.depth.height = 240;
  p.depth.fx = p.depth.fy = 212.0;
  p.depth.cx = 211.5;
  p.depth.cy = 119.5;
  p.depth.rate_hz = 15.0;
  p.colour.width = 424;
  p.colour.height = 240;
  p.colour.fx = p.colour.fy = 307.5;
  p.colour.cx = 211.5;
  p.colour.cy = 119.5;
  return p;
}

SensorProfile KinectV1() {
  // Structured light with a 75 mm projector-camera baseline; depth error ~1.5 mm at 1 m,
  // growing with z^2 (Khoshelham and Elberink, Sensors 2012), i.e. ~0.07 px of disparity.
  SensorProfile p;
  p.name = "kinect-v1";
  p.depth.width = 640;
  p.depth.fx = p.depth.fy = 525.0;
  p.depth.cx = 319.5;
  p.depth.baseline_m = 0.075;
  p.depth.subpixel_sigma_px = 0.07;
  p.depth.disparity_search_px = 79;  // min-Z ~0.5 m
  p.depth.dropout_start_m = 3.5;
  p.depth.max_range_m = 6.0;
  p.colour.fx = p.colour.fy = 525.0;
  p.colour.t_depth_colour = Eigen::Vector3d(0.025, 0.0, 0.0);
  p.colour.rolling_shutter_s = 0.03;
  return p;
}

int LineOf(const YAML::Node& node) { return node.Mark().line >= 0 ? node.Mark().line + 1 : 0; }

}  // namespace

std::vector<std::string> SensorProfile::Validate() const {
  std::vector<std::string> problems;
  const auto positive = [&](double v, const char* what) {
    if (!(v > 0.0) || !std::isfinite(v)) problems.push_back(std::string(what) + " must be positive");
  };
  positive(depth.width, "depth.width");
  positive(depth.height, "depth.height");
  positive(depth.fx, "depth.fx");
  positive(depth.fy, "depth.fy");
  positive(depth.baseline_m, "depth.baseline_m");
  positive(depth.depth_unit_m, "depth.depth_unit_m");
  positive(depth.rate_hz, "depth.rate_hz");
  positive(depth.disparity_search_px, "depth.disparity_search_px");
  positive(depth.max_range_m, "depth.max_range_m");
  if (!(depth.subpixel_sigma_px >= 0.0)) problems.push_back("depth.subpixel_sigma_px must be >= 0");
  if (!(depth.dropout_per_m >= 0.0)) problems.push_back("depth.dropout_per_m must be >= 0");
  positive(colour.width, "colour.width");
  positive(colour.height, "colour.height");
  positive(colour.fx, "colour.fx");
  positive(colour.fy, "colour.fy");
  positive(colour.exposure_s, "colour.exposure_s");
  positive(colour.full_well_e, "colour.full_well_e");
  if (!(colour.rolling_shutter_s >= 0.0)) problems.push_back("colour.rolling_shutter_s must be >= 0");
  positive(imu.rate_hz, "imu.rate_hz");
  if (!(imu.gyro_noise_density >= 0.0) || !(imu.accel_noise_density >= 0.0)) {
    problems.push_back("imu noise densities must be >= 0");
  }
  if (!(imu.gyro_bias_random_walk >= 0.0) || !(imu.accel_bias_random_walk >= 0.0)) {
    problems.push_back("imu bias random walks must be >= 0");
  }
  if (!(imu.accel_bias_sigma >= 0.0) || !(imu.gyro_bias_sigma >= 0.0)) {
    problems.push_back("imu bias sigmas must be >= 0");
  }
  return problems;
}

std::vector<std::string> ProfileNames() { return {"d435i-848", "d435i-640", "d435i-424", "kinect-v1"}; }

SensorProfile NamedProfile(const std::string& name) {
  if (name == "d435i-848" || name == "d435i") return SensorProfile{};
  if (name == "d435i-640") return D435i640();
  if (name == "d435i-424") return D435i424();
  if (name == "kinect-v1") return KinectV1();
  std::string known;
  for (const std::string& n : ProfileNames()) known += (known.empty() ? "" : ", ") + n;
  throw InputError("", "unknown sensor profile '" + name + "' (known: " + known + ")", 0, "base");
}

SensorProfile ParseProfileYaml(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(source, "invalid YAML: " + e.msg, e.mark.line + 1);
  }
  if (!root.IsMap()) throw InputError(source, "a sensor profile must be a YAML mapping", LineOf(root));
  SensorProfile profile;
  if (root["base"]) {
    try {
      profile = NamedProfile(root["base"].as<std::string>());
    } catch (const InputError& e) {
      throw InputError(source, e.problem(), LineOf(root["base"]), "base");
    }
    profile.name = root["base"].as<std::string>();
  }
  std::vector<Field> fields = FieldsOf(profile);
  for (const auto& entry : root) {
    const std::string section = entry.first.as<std::string>();
    if (section == "base") continue;
    if (section != "depth" && section != "colour" && section != "imu") {
      throw InputError(source, "unknown key (expected base, depth, colour, imu)", LineOf(entry.first), section);
    }
    if (!entry.second.IsMap()) throw InputError(source, "must be a mapping", LineOf(entry.second), section);
    for (const auto& item : entry.second) {
      const std::string key = item.first.as<std::string>();
      const std::string path = section + "." + key;
      Field* field = nullptr;
      for (Field& f : fields) {
        if (section == f.section && key == f.key) field = &f;
      }
      if (!field) throw InputError(source, "unknown key", LineOf(item.first), path);
      try {
        if (auto* d = std::get_if<double*>(&field->target)) {
          **d = item.second.as<double>();
        } else if (auto* i = std::get_if<int*>(&field->target)) {
          **i = item.second.as<int>();
        } else {
          const YAML::Node& v = item.second;
          if (!v.IsSequence() || v.size() != 3) throw YAML::Exception(v.Mark(), "not 3 numbers");
          **std::get_if<Eigen::Vector3d*>(&field->target) =
              Eigen::Vector3d(v[0].as<double>(), v[1].as<double>(), v[2].as<double>());
        }
      } catch (const YAML::Exception&) {
        throw InputError(source,
                         std::get_if<int*>(&field->target)      ? "must be an integer"
                         : std::get_if<double*>(&field->target) ? "must be a number"
                                                                : "must be [x, y, z]",
                         LineOf(item.second), path);
      }
    }
  }
  const auto problems = profile.Validate();
  if (!problems.empty()) throw InputError(source, problems.front());
  return profile;
}

SensorProfile LoadProfileYaml(const std::string& path) { return ParseProfileYaml(ReadFileBytes(path), path); }

std::string ToYaml(const SensorProfile& const_profile) {
  SensorProfile profile = const_profile;  // the field table wants mutable targets
  std::ostringstream out;
  out << "# bimslam sensor profile (" << profile.name << ")\n";
  for (const std::string& known : ProfileNames()) {
    if (known == profile.name) out << "base: " << known << "\n";
  }
  const char* current = "";
  char number[64];
  for (const Field& f : FieldsOf(profile)) {
    if (std::string(current) != f.section) {
      out << f.section << ":\n";
      current = f.section;
    }
    out << "  " << f.key << ": ";
    if (const auto* d = std::get_if<double*>(&f.target)) {
      std::snprintf(number, sizeof(number), "%.17g", **d);
      out << number;
    } else if (const auto* i = std::get_if<int*>(&f.target)) {
      out << **i;
    } else {
      const Eigen::Vector3d& v = **std::get_if<Eigen::Vector3d*>(&f.target);
      out << '[';
      for (int k = 0; k < 3; ++k) {
        std::snprintf(number, sizeof(number), "%.17g", v[k]);
        out << (k ? ", " : "") << number;
      }
      out << ']';
    }
    out << '\n';
  }
  return out.str();
}

}  // namespace bimslam::sim
