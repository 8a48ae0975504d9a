#include "bimslam/sim/frame_source.h"

#include <gtest/gtest.h>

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
    EXPECT_TRUE(f->T_w_c->IsApprox(walk.PoseAt(f->frame.t_ns) * Pose(Eigen::Quaterniond::Identity(),
                                                                        render.profile.colour.t_depth_colour),
                                   1e-9, 1e-9));
    EXPECT_EQ(f->frame.t_ns, std::llround((frames - 1) * 1e9 / 30.0));  // nearest nanosecond
    ASSERT_TRUE(f->frame.labels);
  }
  EXPECT_EQ(frames, 3);
}

}  // namespace
}  // namespace bimslam::sim
