#include "bimslam/sim/dataset_writer.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "bimslam/bim/io.h"
#include "bimslam/core/input_error.h"
#include "bimslam/scenes/gltf_io.h"
#include "bimslam/sim/frame_source.h"
#include "support/orbslam3_settings.h"
#include "support/test_support.h"

namespace bimslam::sim {
namespace {

using bimslam::testing::ReadText;
using bimslam::testing::TempDir;
using bimslam::testing::WriteText;

SimScenario Short() {
  return ParseSimScenario("preset: cs2-mid\nseed: 3\nsensor: d435i-640\nduration_s: 4\n", "short.yaml");
}

TEST(Export, ReadsBackAsTheFramesThatWereRendered) {
  TempDir dir;
  const SimScenario scenario = Short();
  const SimSetup setup = BuildSimSetup(scenario);
  const EmbreeDevice device;
  const WorkerPool pool(2);
  const std::string out = dir.File("ds");
  const ExportSummary summary = ExportDataset(setup, scenario, device, pool, out, 4);
  EXPECT_EQ(summary.frames, 4u);
  EXPECT_GT(summary.imu_samples, 15u);  // 0.1 s at 200 Hz
  EXPECT_FALSE(std::filesystem::exists(out + ".partial"));

  // Render the same frames directly and compare with what the TUM reader gives back.
  RenderOptions options;
  options.profile = scenario.sensor;
  const Renderer renderer(setup.scene, options, device, pool);
  SimulatorSource direct(renderer, setup.trajectory, scenario.seed, 4);
  CameraModel camera = CameraPreset("d435i");
  TumSource read(out, camera, kExportDepthFactor);
  ASSERT_EQ(read.size(), 4u);
  while (auto expected = direct.Next()) {
    const auto got = read.Next();
    ASSERT_TRUE(got);
    EXPECT_LE(std::llabs(got->frame.t_ns - expected->frame.t_ns), 500);  // 6 decimals in the file
    EXPECT_EQ(0, std::memcmp(got->frame.colour.data(), expected->frame.colour.data(), 3 * 640 * 480));
    for (int v = 0; v < 480; v += 3) {
      for (int u = 0; u < 640; u += 3) {
        const float a = got->frame.depth(u, v), b = expected->frame.depth(u, v);
        ASSERT_EQ(std::isnan(a), std::isnan(b)) << u << "," << v;
        if (!std::isnan(a)) {
          EXPECT_NEAR(a, b, 0.5 / kExportDepthFactor + 1e-6);  // PNG quantisation
        }
      }
    }
    ASSERT_TRUE(got->T_w_c);
    EXPECT_TRUE(got->T_w_c->IsApprox(*expected->T_w_c, 1e-8, 1e-8));
  }
  // The exact depth, labels, prior and scene are there and readable.
  const cv::Mat gt = cv::imread(out + "/depth_gt/0.000000.tiff", cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(gt.empty());
  EXPECT_EQ(gt.type(), CV_32FC1);
  EXPECT_EQ(cv::imread(out + "/labels/0.000000.png", cv::IMREAD_UNCHANGED).type(), CV_16UC1);
  EXPECT_EQ(cv::imread(out + "/depth_raw/0.000000.png", cv::IMREAD_UNCHANGED).cols, 640);
  EXPECT_EQ(bim::LoadJson(out + "/bim.json").walls.size(), setup.scene.plan.walls.size());
  EXPECT_EQ(scenes::LoadGlb(out + "/scene.glb").meshes.size(), setup.scene.meshes.size());
  EXPECT_NE(ReadText(out + "/orbslam3_rgbd.yaml").find("RGBD.DepthMapFactor: 5000.0"), std::string::npos);
  EXPECT_EQ(bimslam::testing::OrbSlam3RgbdSettingsProblems(out + "/orbslam3_rgbd.yaml"), std::vector<std::string>{});
  EXPECT_NE(ReadText(out + "/calibration.yaml").find("\nfps: 30 "), std::string::npos);
  EXPECT_NE(ReadText(out + "/labels.json").find("\"bim_wall\""), std::string::npos);
}

// ORB-SLAM3 V1.0 aborts on the first required key its Settings class misses (the viewer's too,
// headless); every sensor profile's settings file is accepted as written.
TEST(Export, OrbSlam3SettingsCarryEveryKeyOrbSlam3V1Requires) {
  TempDir dir;
  for (const char* name : {"d435i-848", "d435i-640", "d435i-424", "kinect-v1"}) {
    const SensorProfile profile = NamedProfile(name);
    const std::string path = dir.File(std::string(name) + ".yaml");
    const std::string text = OrbSlam3RgbdYaml(profile);
    WriteText(path, text);
    EXPECT_EQ(bimslam::testing::OrbSlam3RgbdSettingsProblems(path), std::vector<std::string>{}) << name;
    EXPECT_EQ(text.rfind("%YAML:1.0\n", 0), 0u);
    const cv::FileStorage fs(path, cv::FileStorage::READ);
    EXPECT_NEAR(static_cast<double>(fs["Camera1.fx"]), profile.colour.fx, 1e-6) << name;
    EXPECT_NEAR(static_cast<double>(fs["Camera1.cy"]), profile.colour.cy, 1e-6) << name;
    EXPECT_EQ(static_cast<int>(fs["Camera.width"]), profile.colour.width) << name;
    EXPECT_EQ(static_cast<int>(fs["Camera.height"]), profile.colour.height) << name;
    EXPECT_EQ(static_cast<int>(fs["Camera.fps"]), std::lround(profile.depth.rate_hz)) << name;
    EXPECT_NEAR(static_cast<double>(fs["Stereo.b"]), profile.depth.baseline_m, 1e-6) << name;
    EXPECT_EQ(static_cast<double>(fs["RGBD.DepthMapFactor"]), kExportDepthFactor) << name;
  }
  // The check finds what ORB-SLAM3 would abort on: any one required key left out (the exporter's
  // old file lacked the viewer's), or an integer written as a real.
  const std::string text = OrbSlam3RgbdYaml(NamedProfile("d435i-640"));
  for (const bimslam::testing::RequiredSetting& s : bimslam::testing::OrbSlam3RgbdRequiredSettings()) {
    const std::string key = std::string(s.key) + ": ";
    const size_t at = text.find("\n" + key);
    ASSERT_NE(at, std::string::npos) << s.key;
    const std::string without = text.substr(0, at + 1) + text.substr(text.find('\n', at + 1) + 1);
    WriteText(dir.File("without.yaml"), without);
    const std::vector<std::string> problems = bimslam::testing::OrbSlam3RgbdSettingsProblems(dir.File("without.yaml"));
    EXPECT_NE(std::find(problems.begin(), problems.end(), std::string(s.key) + " required parameter does not exist"),
              problems.end())
        << s.key;
  }
  std::string real_width = text;
  real_width.replace(real_width.find("Camera.width: 640"), 17, "Camera.width: 640.0");
  WriteText(dir.File("real.yaml"), real_width);
  EXPECT_EQ(bimslam::testing::OrbSlam3RgbdSettingsProblems(dir.File("real.yaml")),
            std::vector<std::string>{"Camera.width parameter must be an integer number"});
}

TEST(Export, NeverTouchesAFolderInUse) {
  TempDir dir;
  const SimScenario scenario = Short();
  const SimSetup setup = BuildSimSetup(scenario);
  const EmbreeDevice device;
  const WorkerPool pool(1);
  std::filesystem::create_directories(dir.File("busy"));
  WriteText(dir.File("busy/notes.txt"), "mine");
  EXPECT_THROW(ExportDataset(setup, scenario, device, pool, dir.File("busy"), 1), InputError);
  EXPECT_EQ(ReadText(dir.File("busy/notes.txt")), "mine");
}

void ExpectScenarioError(const std::string& text, int line, const std::string& key, const std::string& words) {
  bimslam::testing::ExpectInputError([&] { ParseSimScenario(text, "s.yaml"); }, "s.yaml", line, key, words, text);
}

TEST(SimScenario, StrictParsing) {
  ExpectScenarioError("preset: cs1\ncolour: red\n", 2, "colour", "unknown key");
  ExpectScenarioError("preset: cs1\nstage: painted\n", 2, "stage", "unknown stage");
  ExpectScenarioError("preset: cs1\nseed: -4\n", 2, "seed", "non-negative integer");
  ExpectScenarioError("preset: cs1\nwalk: {speed: 1}\n", 2, "walk.speed", "unknown key");
  ExpectScenarioError("preset: cs1\nsensor: zed\n", 2, "sensor", "unknown sensor profile");
  ExpectScenarioError("stage: cs-mid\n", 0, "preset/bim", "exactly one");
  ExpectScenarioError("preset: cs1\nwaypoints: [[1, 2, 3]]\n", 2, "waypoints", "[x, y]");
  ExpectScenarioError("preset: cs1\npath_length_m: 40\n", 0, "duration_s", "needs duration_s");
  ExpectScenarioError("preset: cs1\ntiming: {jitter_sigma_s: 0.5}\n", 2, "timing", "jitter_sigma_s");
  const SimScenario s = ParseSimScenario(
      "preset: office1\nsensor: {base: d435i-848, depth: {subpixel_sigma_px: 0.1}}\nwalk: {peak_speed: 0.3}\n", "s.yaml");
  EXPECT_EQ(s.sensor.depth.width, 848);
  EXPECT_EQ(s.sensor.depth.subpixel_sigma_px, 0.1);
  EXPECT_EQ(s.walk.peak_speed, 0.3);
}

}  // namespace
}  // namespace bimslam::sim

namespace bimslam::sim {
namespace {

TEST(SimScenario, SetupWalksTheRequestedLengthAndTime) {
  const SimSetup a = BuildSimSetup(ParseSimScenario("preset: cs1\npath_length_m: 25\nduration_s: 150\n", "a.yaml"));
  EXPECT_NEAR(a.trajectory.PathLength(), 25.0, 1e-9);
  EXPECT_NEAR((a.trajectory.end_ns() - a.trajectory.start_ns()) * 1e-9, 150.0, 1e-6);
  const SimSetup b = BuildSimSetup(ParseSimScenario("preset: cs1\nwaypoints: [[1, 1], [3, 1.5]]\n", "b.yaml"));
  EXPECT_NEAR(b.trajectory.PathLength(), std::hypot(2.0, 0.5), 1e-9);
  EXPECT_NEAR(b.trajectory.PoseAt(b.trajectory.end_ns()).translation().x(), 3.0, 1e-9);
}

}  // namespace
}  // namespace bimslam::sim
