// A stand-in for ORB-SLAM3's Examples/RGB-D/rgbd_tum, for the external peer's tests (ORB-SLAM3
// is not built here). Same interface:
//
//   rgbd_tum_standin VOCABULARY SETTINGS SEQUENCE ASSOCIATIONS
//
// It checks the vocabulary is a file, the settings carry every key ORB-SLAM3 V1.0 requires
// (exits with status 255 as ORB-SLAM3's exit(-1) does, naming the first missing key), reads the
// associations and the first colour and depth image (their size must be the settings'), and
// writes CameraTrajectory.txt into its working folder in TUM format: the export's ground truth
// in the first frame's camera frame, moved by a few millimetres (a deterministic wobble), with
// the associations' own timestamps.
//
// STANDIN_BEHAVIOUR picks a failure instead: fail (exit 3), hang (never ends), garbage (a
// trajectory that is not one), empty (an empty trajectory), silent (no trajectory), crash
// (SIGABRT). STANDIN_SKIP_FIRST=N reports no pose for the first N frames (initialising).
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bimslam/core/input_error.h"
#include "bimslam/core/trajectory_io.h"
#include "support/orbslam3_settings.h"

namespace {

struct Frame {
  std::string stamp, rgb, depth;
};

std::vector<Frame> ReadAssociations(const std::string& path) {
  std::vector<Frame> frames;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    Frame f;
    std::string depth_stamp;
    if (words >> f.stamp >> f.rgb >> depth_stamp >> f.depth) frames.push_back(f);
  }
  return frames;
}

std::string Behaviour() {
  const char* b = std::getenv("STANDIN_BEHAVIOUR");
  return b ? b : "track";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::cerr << "\nUsage: ./rgbd_tum path_to_vocabulary path_to_settings path_to_sequence path_to_association\n";
    return 1;
  }
  const std::string vocabulary = argv[1], settings = argv[2], sequence = argv[3], associations = argv[4];
  if (!std::filesystem::is_regular_file(vocabulary)) {
    std::cerr << "Wrong path to vocabulary.\nFalied to open at: " << vocabulary << "\n";
    return 255;
  }
  const std::vector<std::string> problems = bimslam::testing::OrbSlam3RgbdSettingsProblems(settings);
  if (!problems.empty()) {
    std::cerr << problems.front() << ", aborting...\n";
    return 255;
  }
  const std::vector<Frame> frames = ReadAssociations(associations);
  if (frames.empty()) {
    std::cerr << "\nNo images found in provided path.\n";
    return 1;
  }
  const cv::FileStorage fs(settings, cv::FileStorage::READ);
  const int width = fs["Camera.width"], height = fs["Camera.height"];
  const cv::Mat rgb = cv::imread(sequence + "/" + frames.front().rgb, cv::IMREAD_UNCHANGED);
  const cv::Mat depth = cv::imread(sequence + "/" + frames.front().depth, cv::IMREAD_UNCHANGED);
  if (rgb.empty() || depth.empty()) {
    std::cerr << "\nFailed to load image at: " << sequence << "/" << frames.front().rgb << "\n";
    return 1;
  }
  if (rgb.cols != width || rgb.rows != height || depth.cols != width || depth.rows != height ||
      depth.type() != CV_16UC1) {
    std::cerr << "images are " << rgb.cols << "x" << rgb.rows << " and " << depth.cols << "x" << depth.rows
              << " (depth type " << depth.type() << "), the settings say " << width << "x" << height << "\n";
    return 1;
  }
  for (const Frame& f : frames) {
    if (!std::filesystem::is_regular_file(sequence + "/" + f.rgb) ||
        !std::filesystem::is_regular_file(sequence + "/" + f.depth)) {
      std::cerr << "\nFailed to load image at: " << sequence << "/" << f.rgb << "\n";
      return 1;
    }
  }
  std::cout << "Images in the sequence: " << frames.size() << "\n" << std::flush;

  const std::string behaviour = Behaviour();
  if (behaviour == "fail") {
    std::cerr << "stand-in told to fail\n";
    return 3;
  }
  if (behaviour == "crash") std::abort();
  if (behaviour == "hang") {
    for (;;) std::this_thread::sleep_for(std::chrono::seconds(1));
  }
  if (behaviour == "silent") return 0;
  std::ofstream out("CameraTrajectory.txt");
  if (behaviour == "empty") return 0;
  if (behaviour == "garbage") {
    out << "this is not a trajectory\n1.0 2.0 3.0\n";
    return 0;
  }
  bimslam::StampedTrajectory truth;
  try {
    truth = bimslam::ReadTumTrajectory(sequence + "/groundtruth.txt");
  } catch (const bimslam::InputError& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
  if (truth.size() != frames.size()) {
    std::cerr << "groundtruth.txt has " << truth.size() << " poses for " << frames.size() << " frames\n";
    return 1;
  }
  const char* skip_text = std::getenv("STANDIN_SKIP_FIRST");
  const size_t skip = skip_text ? std::strtoul(skip_text, nullptr, 10) : 0;
  if (skip >= frames.size()) return 0;
  // The world of the trajectory is the first tracked frame's camera, as ORB-SLAM3's is.
  const bimslam::Pose T_c0_w = truth[skip].T_w_c.Inverse();
  out << std::fixed;
  for (size_t i = skip; i < frames.size(); ++i) {
    const double k = static_cast<double>(i);
    const Eigen::Vector3d wobble = 0.002 * Eigen::Vector3d(std::sin(0.7 * k), std::cos(1.3 * k), std::sin(0.3 * k));
    const bimslam::Pose T_c0_c = T_c0_w * truth[i].T_w_c;
    const Eigen::Vector3d t = T_c0_c.translation() + (i == skip ? Eigen::Vector3d::Zero() : wobble);
    const Eigen::Quaterniond q = T_c0_c.quaternion();
    char line[256];
    std::snprintf(line, sizeof line, "%s %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", frames[i].stamp.c_str(), t.x(), t.y(),
                  t.z(), q.x(), q.y(), q.z(), q.w());
    out << line;
  }
  std::cout << "Saving camera trajectory to CameraTrajectory.txt ...\n";
  return out ? 0 : 1;
}
