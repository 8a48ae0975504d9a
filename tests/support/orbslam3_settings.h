// What ORB-SLAM3 V1.0 requires of an RGB-D settings file in its File.version "1.0" form, checked
// as its Settings class reads the file (OpenCV FileStorage): each required key present, integers
// stored as integers, reals as reals or integers, strings as strings. Used by the exporter's test
// and by the rgbd_tum stand-in, so that a run through the stand-in fails as ORB-SLAM3 would.
// The list comes from reading ORB-SLAM3 V1.0's src/Settings.cc (readCamera1, readImageInfo,
// readRGBD, readORB, readViewer): the viewer's keys are required even when it runs headless.
#pragma once

#include <opencv2/core/persistence.hpp>

#include <fstream>
#include <string>
#include <vector>

namespace bimslam::testing {

enum class SettingType { kReal, kInt, kString };

struct RequiredSetting {
  const char* key;
  SettingType type;
};

inline const std::vector<RequiredSetting>& OrbSlam3RgbdRequiredSettings() {
  static const std::vector<RequiredSetting> keys = {
      {"File.version", SettingType::kString},
      {"Camera.type", SettingType::kString},
      {"Camera1.fx", SettingType::kReal},
      {"Camera1.fy", SettingType::kReal},
      {"Camera1.cx", SettingType::kReal},
      {"Camera1.cy", SettingType::kReal},
      {"Camera.width", SettingType::kInt},
      {"Camera.height", SettingType::kInt},
      {"Camera.fps", SettingType::kInt},
      {"Camera.RGB", SettingType::kInt},
      {"RGBD.DepthMapFactor", SettingType::kReal},
      {"Stereo.ThDepth", SettingType::kReal},
      {"Stereo.b", SettingType::kReal},
      {"ORBextractor.nFeatures", SettingType::kInt},
      {"ORBextractor.scaleFactor", SettingType::kReal},
      {"ORBextractor.nLevels", SettingType::kInt},
      {"ORBextractor.iniThFAST", SettingType::kInt},
      {"ORBextractor.minThFAST", SettingType::kInt},
      {"Viewer.KeyFrameSize", SettingType::kReal},
      {"Viewer.KeyFrameLineWidth", SettingType::kReal},
      {"Viewer.GraphLineWidth", SettingType::kReal},
      {"Viewer.PointSize", SettingType::kReal},
      {"Viewer.CameraSize", SettingType::kReal},
      {"Viewer.CameraLineWidth", SettingType::kReal},
      {"Viewer.ViewpointX", SettingType::kReal},
      {"Viewer.ViewpointY", SettingType::kReal},
      {"Viewer.ViewpointZ", SettingType::kReal},
      {"Viewer.ViewpointF", SettingType::kReal},
  };
  return keys;
}

// Every problem ORB-SLAM3 V1.0 would abort on, in its words where it has them; empty when the
// file is accepted.
inline std::vector<std::string> OrbSlam3RgbdSettingsProblems(const std::string& path) {
  std::vector<std::string> problems;
  std::string first_line;
  std::getline(std::ifstream(path), first_line);
  if (first_line.rfind("%YAML:1.0", 0) != 0) problems.push_back("the first line is not %YAML:1.0");
  cv::FileStorage settings;
  try {
    settings.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    problems.push_back(std::string("cannot be read by OpenCV FileStorage: ") + e.what());
    return problems;
  }
  if (!settings.isOpened()) {
    problems.push_back("could not open configuration file at: " + path);
    return problems;
  }
  const auto check = [&](const std::string& key, SettingType type) {
    const cv::FileNode node = settings[key];
    if (node.empty()) {
      problems.push_back(key + " required parameter does not exist");
    } else if (type == SettingType::kInt && !node.isInt()) {
      problems.push_back(key + " parameter must be an integer number");
    } else if (type == SettingType::kReal && !node.isReal() && !node.isInt()) {
      problems.push_back(key + " parameter must be a real number");
    } else if (type == SettingType::kString && !node.isString()) {
      problems.push_back(key + " parameter must be a string");
    }
  };
  for (const RequiredSetting& s : OrbSlam3RgbdRequiredSettings()) check(s.key, s.type);
  // Without File.version "1.0" ORB-SLAM3 reads the file the old way, with other keys.
  if (settings["File.version"].isString() && settings["File.version"].string() != "1.0") {
    problems.push_back("File.version is not \"1.0\"");
  }
  if (settings["Camera.type"].isString() && settings["Camera.type"].string() != "PinHole" &&
      settings["Camera.type"].string() != "Rectified") {
    problems.push_back("Camera.type must be PinHole or Rectified for an RGB-D camera");
  }
  // A distorted pinhole: with k1 the other three coefficients are required too.
  if (!settings["Camera1.k1"].empty()) {
    for (const char* key : {"Camera1.k1", "Camera1.k2", "Camera1.p1", "Camera1.p2"}) check(key, SettingType::kReal);
  }
  return problems;
}

}  // namespace bimslam::testing
