#include "bimslam/sim/frame_source.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/core.hpp>

#include <algorithm>

#include "bimslam/core/input_error.h"
#include "bimslam/scenes/builder.h"
#include "bimslam/scenes/floor_plan.h"
#include "support/test_support.h"

namespace bimslam::sim {
namespace {

using bimslam::testing::SharedData;
using bimslam::testing::TempDir;
using bimslam::testing::WriteText;

TEST(TumSource, ReadsTheSharedFreiburg2Subset) {
  const std::string folder = SharedData("rgbd/tum_fr2_desk_50");
  BIMSLAM_REQUIRE_SHARED(folder);
  TumSource source(folder, CameraPreset("tum-fr2"));
  EXPECT_EQ(source.size(), 50u);
  EXPECT_DOUBLE_EQ(source.camera().fx, 520.9);
  size_t frames = 0, with_truth = 0;
  std::int64_t last = 0;
  while (auto f = source.Next()) {
    ++frames;
    with_truth += f->T_w_c.has_value();
    EXPECT_GT(f->frame.t_ns, last);
    last = f->frame.t_ns;
    EXPECT_EQ(f->frame.depth.width(), 640);
    // A desk scene at 0.5-4 m: most pixels valid and in range.
    int valid = 0;
    for (int v = 0; v < 480; v += 8) {
      for (int u = 0; u < 640; u += 8) {
        const float z = f->frame.depth(u, v);
        if (std::isnan(z)) continue;
        ++valid;
        EXPECT_GT(z, 0.3f);
        EXPECT_LT(z, 12.0f);  // the Kinect reports up to ~10.5 m at the far end of its code range
      }
    }
    EXPECT_GT(valid, 60 * 80 / 2);
  }
  EXPECT_EQ(frames, 50u);
  EXPECT_EQ(with_truth, 50u);  // motion capture at 100 Hz: always within 0.02 s
}

TEST(IclSource, ReadsTheSharedOfficeSubset) {
  const std::string folder = SharedData("rgbd/icl_office_kt3_100");
  BIMSLAM_REQUIRE_SHARED(folder);
  IclSource source(folder);
  EXPECT_GE(source.size(), 100u);
  EXPECT_DOUBLE_EQ(source.camera().fx, 481.2);
  auto first = source.Next();
  ASSERT_TRUE(first);
  ASSERT_TRUE(first->T_w_c);
  EXPECT_EQ(first->frame.t_ns, 1000000000 / 30);  // frame 1 at 30 Hz
}

// Median disagreement between frame j's depth and frame i's depth carried over by the ground
// truth: a wrong pose convention shows up as centimetres to decimetres.
double CrossFrameDepthError(const SourceFrame& a, const SourceFrame& b, const CameraModel& cam) {
  const Pose T_b_a = b.T_w_c->Inverse() * *a.T_w_c;
  std::vector<double> errors;
  for (int v = 20; v < 460; v += 6) {
    for (int u = 20; u < 620; u += 6) {
      const float z = a.frame.depth(u, v);
      if (std::isnan(z)) continue;
      const Eigen::Vector3d p_b = T_b_a * cam.Unproject(Eigen::Vector2d(u, v), z);
      const auto uv = cam.Project(p_b);
      if (!uv || !cam.InImage(*uv)) continue;
      const float zb = b.frame.depth(static_cast<int>(std::lround(uv->x())), static_cast<int>(std::lround(uv->y())));
      if (!std::isnan(zb)) errors.push_back(std::abs(zb - p_b.z()));
    }
  }
  std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
  return errors.empty() ? 1e9 : errors[errors.size() / 2];
}

TEST(IclSource, TheDataDecideTheYConvention) {
  const std::string folder = SharedData("rgbd/icl_office_kt3_100");
  BIMSLAM_REQUIRE_SHARED(folder);
  double error[2];
  for (int reflect = 0; reflect < 2; ++reflect) {
    IclSource source(folder, reflect == 1);
    std::vector<SourceFrame> frames;
    while (auto f = source.Next()) frames.push_back(*f);
    ASSERT_GT(frames.size(), 60u);
    error[reflect] = CrossFrameDepthError(frames[0], frames[60], source.camera());
  }
  // With y reflected the two frames agree to the sensor noise; without, they do not.
  EXPECT_LT(error[1], 0.02);
  EXPECT_LT(error[1], 0.5 * error[0]) << "reflected " << error[1] << " vs as published " << error[0];
}

TEST(FrameSources, BadInputNamesTheFile) {
  TempDir dir;
  EXPECT_THROW(TumSource(dir.path().string(), CameraPreset("tum-fr1")), InputError);  // no rgb.txt
  WriteText(dir.File("rgb.txt"), "2.0 rgb/a.png\n1.0 rgb/b.png\n");
  WriteText(dir.File("depth.txt"), "2.0 depth/a.png\n");
  try {
    TumSource(dir.path().string(), CameraPreset("tum-fr1"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("rgb.txt:2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("must increase"), std::string::npos) << e.what();
  }
  WriteText(dir.File("rgb.txt"), "2.0 rgb/a.png\n");
  TumSource source(dir.path().string(), CameraPreset("tum-fr1"));
  try {
    source.Next();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("a.png"), std::string::npos) << e.what();
  }
  // An image of the wrong size.
  const std::string small = dir.File("small.png");
  {
    const std::string png = bimslam::testing::ReadText(SharedData("rgbd/icl_office_kt3_100/depth/0.png"));
    if (!png.empty()) {
      WriteText(small, png);
      CameraModel other = CameraPreset("tum-fr1");
      other.width = 320;
      EXPECT_THROW(ReadDepthPng(small, 5000.0, other), InputError);
    }
  }
  WriteText(dir.File("corrupt.png"), "not a png");
  EXPECT_THROW(ReadColourPng(dir.File("corrupt.png"), CameraPreset("tum-fr1")), InputError);
  EXPECT_THROW(CameraPreset("kinect-v9"), InputError);
}

TEST(CameraPresets, DepthIsReadAtEachCamerasCalibratedScale) {
  TempDir dir;
  cv::Mat raw(480, 640, CV_16UC1, cv::Scalar(5208));
  raw.at<std::uint16_t>(0, 0) = 0;  // no reading
  ASSERT_TRUE(cv::imwrite(dir.File("d.png"), raw));
  // TUM stores 5000 units per metre; freiburg2's published correction reads the same code as 4 % nearer.
  EXPECT_EQ(CameraPresetDepthFactor("tum-fr1"), 5000.0);
  EXPECT_EQ(CameraPresetDepthFactor("tum-fr2"), 5208.0);
  // The Kinect v1 (0.07 px over 75 mm at f 525) for TUM and ICL-NUIM; the D435's 640x480 depth
  // mode (0.08 px over 50 mm at f 383) for d435i.
  EXPECT_NEAR(CameraPresetDepthNoise("tum-fr1"), 0.07 / (525.0 * 0.075), 1e-12);
  EXPECT_NEAR(CameraPresetDepthNoise("icl-nuim"), 0.07 / (525.0 * 0.075), 1e-12);
  EXPECT_NEAR(CameraPresetDepthNoise("d435i"), 0.08 / (383.0 * 0.05), 1e-12);
  EXPECT_THROW(CameraPresetDepthNoise("kinect-v9"), InputError);
  const Image<float> fr1 = ReadDepthPng(dir.File("d.png"), CameraPresetDepthFactor("tum-fr1"), CameraPreset("tum-fr1"));
  const Image<float> fr2 = ReadDepthPng(dir.File("d.png"), CameraPresetDepthFactor("tum-fr2"), CameraPreset("tum-fr2"));
  EXPECT_FLOAT_EQ(fr1(5, 5), 5208.0f / 5000.0f);
  EXPECT_FLOAT_EQ(fr2(5, 5), 1.0f);
  EXPECT_TRUE(std::isnan(fr2(0, 0)));
  EXPECT_THROW(CameraPresetDepthFactor("kinect-v9"), InputError);
}

TEST(SimulatorSource, StreamsFramesWithGroundTruth) {
  const scenes::FloorPlan plan = scenes::GenerateFloorPlan(scenes::FindPreset("cs1").plan);
  scenes::SceneOptions options;
  options.stage = scenes::Stage::kCsEarly;
  const scenes::Scene scene = scenes::BuildScene(plan.model, plan.spaces, options);
  const Trajectory walk = Trajectory::Walk(WalkThroughSpaces(scene), WalkOptions{});
  RenderOptions render;
  render.profile = NamedProfile("d435i-640");
  const EmbreeDevice device;
  const WorkerPool pool(2);
  const Renderer renderer(scene, render, device, pool);
  SimulatorSource source(renderer, walk, 9, 3);
  EXPECT_EQ(source.size(), 3u);
  int frames = 0;
  while (auto f = source.Next()) {
    ++frames;
    ASSERT_TRUE(f->T_w_c);
    EXPECT_TRUE(f->T_w_c->IsApprox(
        walk.PoseAt(f->frame.t_ns) * Pose(Eigen::Quaterniond::Identity(), render.profile.colour.t_depth_colour), 1e-9,
        1e-9));
    EXPECT_EQ(f->frame.t_ns, std::llround((frames - 1) * 1e9 / 30.0));  // nearest nanosecond
    ASSERT_TRUE(f->frame.labels);
  }
  EXPECT_EQ(frames, 3);
}

}  // namespace
}  // namespace bimslam::sim

namespace bimslam::sim {
namespace {

// A small fast setup for stream tests: a 160 x 120 camera pair in cs1.
struct SmallSim {
  scenes::Scene scene;
  Trajectory walk;
  RenderOptions options;
  EmbreeDevice device;
  WorkerPool pool{2};
  SmallSim()
      : scene(scenes::BuildScene(scenes::GenerateFloorPlan(scenes::FindPreset("cs1").plan).model, {}, {})),
        walk(Trajectory::Walk({{1, 1, 0}, {4, 1.5, 0}}, WalkOptions{})) {
    options.profile = NamedProfile("d435i-640");
    for (auto* cam : {&options.profile.depth.width, &options.profile.colour.width}) *cam = 160;
    for (auto* cam : {&options.profile.depth.height, &options.profile.colour.height}) *cam = 120;
    options.profile.depth.cx = options.profile.colour.cx = 79.5;
    options.profile.depth.cy = options.profile.colour.cy = 59.5;
    options.profile.depth.fx = options.profile.depth.fy = 96.0;
    options.profile.colour.fx = options.profile.colour.fy = 154.0;
  }
};

TEST(SimulatorSource, TimestampJitterAndFrameDrops) {
  SmallSim sim;
  const Renderer renderer(sim.scene, sim.options, sim.device, sim.pool);
  StreamTiming timing;
  timing.jitter_sigma_s = 0.001;
  SimulatorSource jittered(renderer, sim.walk, 1, 200, timing);
  double sum2 = 0.0;
  int n = 0;
  std::int64_t last = -1;
  while (auto f = jittered.Next()) {
    const double nominal = n * 1e9 / 30.0;
    sum2 += std::pow((f->frame.t_ns - nominal) * 1e-9, 2);
    EXPECT_GT(f->frame.t_ns, last);
    last = f->frame.t_ns;
    ++n;
  }
  ASSERT_EQ(n, 200);
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.001, 0.0002);  // 200 samples: ~5 % sampling error
  timing = StreamTiming{};
  timing.drop_probability = 0.3;
  SimulatorSource dropping(renderer, sim.walk, 2, 200, timing);
  int arrived = 0;
  // Each frame carries the IMU samples since the frame before it, a dropped frame's included:
  // the 200 Hz stream arrives whole, in order, none after its frame.
  std::int64_t last_sample = std::numeric_limits<std::int64_t>::min(), previous_frame = last_sample;
  size_t samples = 0;
  while (auto f = dropping.Next()) {
    ++arrived;
    for (const ImuSample& s : f->frame.imu) {
      EXPECT_GT(s.t_ns, last_sample);
      EXPECT_GT(s.t_ns, previous_frame);
      EXPECT_LE(s.t_ns, f->frame.t_ns);
      last_sample = s.t_ns;
    }
    samples += f->frame.imu.size();
    previous_frame = f->frame.t_ns;
  }
  EXPECT_NEAR(arrived, 140, 4 * std::sqrt(200 * 0.3 * 0.7));  // binomial, 4 sd
  // 200 frames at 30 Hz span 6.63 s: 1327-1328 samples at 200 Hz up to the last frame, less
  // the ~6.7 per frame dropped at the very end, whose samples never arrive (8 such frames in a
  // row at p = 0.3: 7e-5).
  EXPECT_LE(samples, 1328u);
  EXPECT_GE(samples, 1328u - 8 * 7);
  timing.drop_probability = 1.5;
  EXPECT_THROW(SimulatorSource(renderer, sim.walk, 2, 10, timing), InputError);
}

TEST(Renderer, MotionBlurAveragesTheExposure) {
  SmallSim sim;
  RenderOptions blurred = sim.options;
  blurred.motion_blur_samples = 5;
  blurred.noise = false;
  RenderOptions sharp = blurred;
  sharp.motion_blur_samples = 1;
  const Renderer a(sim.scene, sharp, sim.device, sim.pool), b(sim.scene, blurred, sim.device, sim.pool);
  // Standing still, blur changes nothing (up to rounding); turning fast, it does.
  const auto still = [](std::int64_t) {
    return Pose(Eigen::Quaterniond(Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX())), Eigen::Vector3d(2, 2, 1.5));
  };
  const RenderedFrame s1 = a.Render(still, 0, 1), s5 = b.Render(still, 0, 1);
  int max_diff = 0;
  for (int i = 0; i < 160 * 120; ++i)
    max_diff = std::max(max_diff, std::abs(int(s1.colour.data()[i].g) - int(s5.colour.data()[i].g)));
  EXPECT_LE(max_diff, 1);
  const auto turning = [](std::int64_t t) {
    const double yaw = 20.0 * t * 1e-9;  // 20 rad/s: a whip pan
    return Pose(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                   Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX())),
                Eigen::Vector3d(2, 2, 1.5));
  };
  const RenderedFrame t1 = a.Render(turning, 0, 1), t5 = b.Render(turning, 0, 1);
  long changed = 0;
  for (int i = 0; i < 160 * 120; ++i) changed += std::abs(int(t1.colour.data()[i].g) - int(t5.colour.data()[i].g)) > 3;
  EXPECT_GT(changed, 160 * 120 / 20);
}

}  // namespace
}  // namespace bimslam::sim
