#include "bimslam/sim/dataset_writer.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "bimslam/bim/io.h"
#include "bimslam/core/input_error.h"
#include "bimslam/scenes/gltf_io.h"
#include "bimslam/scenes/builder.h"
#include "bimslam/sim/building.h"
#include "bimslam/sim/export_source.h"
#include "bimslam/sim/frame_source.h"
#include "support/orbslam3_settings.h"
#include "support/test_support.h"

namespace bimslam::sim {
namespace {

using bimslam::testing::ReadText;
using bimslam::testing::TempDir;
using bimslam::testing::WriteText;

// Four seconds of cs2-mid at 640x480, built as the benchmark's scenarios build it.
struct ShortWalk {
  scenes::Scene scene;
  Trajectory trajectory;
  ExportSettings settings;
};
ShortWalk Short() {
  const Building b = LoadBuilding("cs2-mid", "", "", 3, "short");
  scenes::SceneOptions options;
  options.seed = 3;
  options.stage = b.stage;
  ShortWalk w{scenes::BuildScene(b.plan, b.spaces, options), {}, {}};
  w.trajectory = WalkScene(w.scene, {}, WalkOptions{}, 0.0, 4.0);
  w.settings.sensor = NamedProfile("d435i-640");
  w.settings.seed = 3;
  return w;
}

TEST(Export, ReadsBackAsTheFramesThatWereRendered) {
  TempDir dir;
  const ShortWalk setup = Short();
  const EmbreeDevice device;
  const WorkerPool pool(2);
  const std::string out = dir.File("ds");
  const ExportSummary summary = ExportDataset(setup.scene, setup.trajectory, setup.settings, device, pool, out, 4);
  EXPECT_EQ(summary.frames, 4u);
  EXPECT_GT(summary.imu_samples, 15u);  // 0.1 s at 200 Hz
  EXPECT_FALSE(std::filesystem::exists(out + ".partial"));

  // Render the same frames directly and compare with what the TUM reader gives back.
  RenderOptions options;
  options.profile = setup.settings.sensor;
  const Renderer renderer(setup.scene, options, device, pool);
  SimulatorSource direct(renderer, setup.trajectory, setup.settings.seed, 4);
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

// An export replays as written: at 424x240 the camera is the export's own, not a preset's, and
// the frames carry exactly the IMU samples the SLAM is given in a run (SimulatorSource's).
TEST(Export, ReplaysAsWrittenWithItsCameraAndTheRunsImu) {
  TempDir dir;
  ShortWalk setup = Short();
  setup.settings.sensor = NamedProfile("d435i-424");
  const EmbreeDevice device;
  const WorkerPool pool(2);
  const std::string out = dir.File("ds");
  ExportDataset(setup.scene, setup.trajectory, setup.settings, device, pool, out, 5);
  ExportSource read(out);
  const ColourCameraProfile& c = setup.settings.sensor.colour;
  EXPECT_EQ(read.camera().width, 424);
  EXPECT_EQ(read.camera().height, 240);
  EXPECT_DOUBLE_EQ(read.camera().fx, c.fx);
  EXPECT_DOUBLE_EQ(read.camera().cy, c.cy);
  EXPECT_EQ(read.calibration().depth_factor, kExportDepthFactor);
  // The depth noise a replay is told: the depth imager's, as the run's SLAM is told it.
  ASSERT_TRUE(read.depth_noise_at_1m());
  EXPECT_DOUBLE_EQ(*read.depth_noise_at_1m(), setup.settings.sensor.depth.NoiseAt1m());
  RenderOptions options;
  options.profile = setup.settings.sensor;
  const Renderer renderer(setup.scene, options, device, pool);
  SimulatorSource direct(renderer, setup.trajectory, setup.settings.seed, 5);
  EXPECT_EQ(direct.depth_noise_at_1m(), read.depth_noise_at_1m());
  size_t frames = 0, samples = 0;
  while (auto expected = direct.Next()) {
    const auto got = read.Next();
    ASSERT_TRUE(got);
    ++frames;
    ASSERT_EQ(got->frame.imu.size(), expected->frame.imu.size()) << "frame " << frames;
    for (size_t i = 0; i < got->frame.imu.size(); ++i, ++samples) {
      const ImuSample &a = got->frame.imu[i], &b = expected->frame.imu[i];
      EXPECT_EQ(a.t_ns, b.t_ns);
      EXPECT_LE((a.gyro - b.gyro).cwiseAbs().maxCoeff(), 5e-10);  // 9 decimals in the file
      EXPECT_LE((a.accel - b.accel).cwiseAbs().maxCoeff(), 5e-10);
    }
  }
  EXPECT_EQ(frames, 5u);
  EXPECT_GT(samples, 50u);  // 4 frame periods at 15 Hz, the IMU at 200 Hz or more
  EXPECT_FALSE(read.Next());
}

TEST(Export, ABrokenCalibrationOrImuNamesTheFileAndWhat) {
  TempDir dir;
  WriteText(dir.File("c.yaml"), "colour: {width: 424, height: 240, fx: 300, fy: 300, cx: 212}\ndepth_factor: 5000\n");
  bimslam::testing::ExpectInputError([&] { ReadExportCalibration(dir.File("c.yaml")); }, dir.File("c.yaml"), 1,
                                     "colour.cy", "missing", "");
  WriteText(dir.File("d.yaml"),
            "colour: {width: 424, height: 240, fx: 300, fy: 300, cx: 212, cy: 120}\ndepth_factor: x\n");
  bimslam::testing::ExpectInputError([&] { ReadExportCalibration(dir.File("d.yaml")); }, dir.File("d.yaml"), 2,
                                     "depth_factor", "number", "");
  // The depth noise needs the depth imager's fx and the baseline, all positive.
  const std::string calibration =
      "colour: {width: 424, height: 240, fx: 300, fy: 300, cx: 212, cy: 120}\n"
      "depth_factor: 5000\nbaseline_m: 0.05\ndisparity_sigma_px: ";
  WriteText(dir.File("e.yaml"), calibration + "0.08\n");
  bimslam::testing::ExpectInputError([&] { ReadExportCalibration(dir.File("e.yaml")); }, dir.File("e.yaml"), 1,
                                     "depth_imager", "missing", "");
  WriteText(dir.File("f.yaml"), calibration +
                                    "0\ndepth_imager: {width: 424, height: 240, fx: 212, fy: 212, "
                                    "cx: 212, cy: 120}\n");
  bimslam::testing::ExpectInputError([&] { ReadExportCalibration(dir.File("f.yaml")); }, dir.File("f.yaml"), 1,
                                     "disparity_sigma_px", "positive", "");
  WriteText(dir.File("imu.txt"), "# t gx gy gz ax ay az\n0.010 0 0 0 0 0 9.8\n0.005 0 0 0 0 0 9.8\n");
  bimslam::testing::ExpectInputError([&] { ReadExportImu(dir.File("imu.txt")); }, dir.File("imu.txt"), 3, "",
                                     "out of order", "");
  WriteText(dir.File("nan.txt"), "0.010 0 nan 0 0 0 9.8\n");
  bimslam::testing::ExpectInputError([&] { ReadExportImu(dir.File("nan.txt")); }, dir.File("nan.txt"), 1, "",
                                     "not finite", "");
  EXPECT_THROW(ExportSource(dir.File("nowhere")), InputError);
}

TEST(Export, NeverTouchesAFolderInUse) {
  TempDir dir;
  const ShortWalk setup = Short();
  const EmbreeDevice device;
  const WorkerPool pool(1);
  std::filesystem::create_directories(dir.File("busy"));
  WriteText(dir.File("busy/notes.txt"), "mine");
  EXPECT_THROW(ExportDataset(setup.scene, setup.trajectory, setup.settings, device, pool, dir.File("busy"), 1),
               InputError);
  EXPECT_EQ(ReadText(dir.File("busy/notes.txt")), "mine");
}

}  // namespace
}  // namespace bimslam::sim
