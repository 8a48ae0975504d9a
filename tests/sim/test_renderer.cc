#include "bimslam/sim/renderer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "bimslam/scenes/builder.h"
#include "bimslam/scenes/floor_plan.h"
#include "bimslam/scenes/materials.h"
#include "bimslam/sim/depth_model.h"
#include "bimslam/sim/noise_stream.h"
#include "bimslam/sim/trajectory.h"
#include "support/image_stats.h"

namespace bimslam::sim {
namespace {

// A camera-facing rectangle z = depth (world = camera frame at the identity pose), covering
// x in [x0, x1] and all of y.
void AddFacingPlane(scenes::Scene& scene, double depth, double x0, double x1, std::uint32_t instance) {
  scenes::Mesh m;
  m.name = "plane";
  m.material = 0;
  m.label = {SemanticClass::kWall, instance, -1, 0};
  const float z = static_cast<float>(depth);
  m.positions = {{float(x0), -50.f, z}, {float(x1), -50.f, z}, {float(x1), 50.f, z}, {float(x0), 50.f, z}};
  m.normals.assign(4, Eigen::Vector3f(0, 0, -1));
  m.uvs.assign(4, Eigen::Vector2f(0, 0));
  m.triangles = {{0, 2, 1}, {0, 3, 2}};
  scene.meshes.push_back(m);
}

scenes::Scene FlatWall(double depth) {
  scenes::Scene scene;
  scene.materials.push_back(scenes::MakeMaterial(scenes::MaterialKind::kPaint, 1));
  AddFacingPlane(scene, depth, -50.0, 50.0, 1);
  return scene;
}

RenderedFrame RenderAtIdentity(const scenes::Scene& scene, const RenderOptions& options, std::uint64_t seed = 7) {
  static const EmbreeDevice device;
  static const WorkerPool pool(2);
  const Renderer renderer(scene, options, device, pool);
  return renderer.Render([](std::int64_t) { return Pose::Identity(); }, 0, seed);
}

TEST(Renderer, FlatWallDepthErrorFollowsTheStereoLaw) {
  RenderOptions options;
  options.flying_pixels = false;
  const DepthImagerProfile& p = options.profile.depth;
  for (double z : {1.0, 2.0, 3.0}) {
    const RenderedFrame f = RenderAtIdentity(FlatWall(z), options);
    double sum2 = 0.0;
    int n = 0;
    // The central 200 x 200 pixels: 40,000 samples, clear of the left invalid band.
    for (int v = 140; v < 340; ++v) {
      for (int u = 324; u < 524; ++u) {
        ASSERT_FALSE(std::isnan(f.depth(u, v))) << u << "," << v;
        EXPECT_NEAR(f.depth_gt(u, v), z, 1e-5);
        sum2 += std::pow(f.depth(u, v) - f.depth_gt(u, v), 2);
        ++n;
      }
    }
    const double law = DepthErrorRms(p, z);
    const double expected = std::sqrt(law * law + p.depth_unit_m * p.depth_unit_m / 12.0);
    EXPECT_NEAR(std::sqrt(sum2 / n), expected, 0.1 * expected) << "z = " << z;
  }
}

TEST(Renderer, TooCloseIsInvalid) {
  RenderOptions options;
  const double min_z = MinDepth(options.profile.depth);
  const RenderedFrame near = RenderAtIdentity(FlatWall(0.9 * min_z), options);
  const RenderedFrame far = RenderAtIdentity(FlatWall(1.1 * min_z), options);
  int near_valid = 0, far_valid = 0;
  for (int v = 200; v < 280; ++v) {
    for (int u = 400; u < 480; ++u) {
      near_valid += !std::isnan(near.depth(u, v));
      far_valid += !std::isnan(far.depth(u, v));
    }
  }
  EXPECT_EQ(near_valid, 0);
  EXPECT_EQ(far_valid, 80 * 80);
}

TEST(Renderer, LeftInvalidBandIsTheDisparityWide) {
  RenderOptions options;
  options.noise = false;
  for (double z : {1.0, 2.0, 4.0}) {
    const RenderedFrame f = RenderAtIdentity(FlatWall(z), options);
    int first_valid = -1;
    for (int u = 0; u < f.depth.width() && first_valid < 0; ++u) {
      if (!std::isnan(f.depth(u, 240))) first_valid = u;
    }
    EXPECT_NEAR(first_valid, LeftInvalidBandPx(options.profile.depth, z), 1.0) << "z = " << z;
  }
}

TEST(Renderer, StereoShadowFallsLeftOfAnOccluder) {
  // A panel at 1 m covering x >= 0 in front of a wall at 3 m: the wall just left of the panel's
  // edge is hidden from the right imager, a band f*b*(1/z1 - 1/z2) wide; right of the edge the
  // panel itself is measured.
  scenes::Scene scene = FlatWall(3.0);
  AddFacingPlane(scene, 1.0, 0.0, 50.0, 2);
  RenderOptions options;
  options.noise = false;
  const RenderedFrame f = RenderAtIdentity(scene, options);
  const DepthImagerProfile& p = options.profile.depth;
  const double edge = p.cx;  // x = 0 projects to the principal point
  const double width = p.fx * p.baseline_m * (1.0 / 1.0 - 1.0 / 3.0);
  int invalid = 0, invalid_right = 0;
  for (int u = 0; u < f.depth.width(); ++u) {
    if (!std::isnan(f.depth(u, 240))) continue;
    if (u > LeftInvalidBandPx(p, 3.0) + 2 && u < edge) ++invalid;  // beyond the left band
    if (u > edge + 1) ++invalid_right;
  }
  EXPECT_NEAR(invalid, width, 1.5);
  EXPECT_EQ(invalid_right, 0);
  EXPECT_EQ(f.labels_depth.instance(static_cast<int>(edge) + 5, 240), 2u);
}

TEST(Renderer, SameSeedSameImagesOtherSeedOtherNoise) {
  const scenes::FloorPlan plan = scenes::GenerateFloorPlan(scenes::FindPreset("office1").plan);
  const scenes::Scene scene = scenes::BuildScene(plan.model, plan.spaces, {});
  const Trajectory walk = Trajectory::Walk(WalkThroughSpaces(scene), WalkOptions{});
  RenderOptions options;
  options.profile = NamedProfile("d435i-640");
  const EmbreeDevice device;
  const auto pose = [&](std::int64_t t) { return walk.PoseAt(t); };
  const WorkerPool one(1), two(2);
  const Renderer a(scene, options, device, one), b(scene, options, device, two);
  const RenderedFrame fa = a.Render(pose, 5000000000, 3), fb = b.Render(pose, 5000000000, 3);
  const size_t depth_bytes = sizeof(float) * fa.depth.width() * fa.depth.height();
  EXPECT_EQ(0, std::memcmp(fa.depth.data(), fb.depth.data(), depth_bytes));  // NaN-safe bitwise
  EXPECT_EQ(0, std::memcmp(fa.colour.data(), fb.colour.data(), 3 * fa.colour.width() * fa.colour.height()));
  EXPECT_EQ(0, std::memcmp(fa.labels_colour.instance.data(), fb.labels_colour.instance.data(),
                           4 * fa.colour.width() * fa.colour.height()));
  const RenderedFrame fc = a.Render(pose, 5000000000, 4);
  EXPECT_NE(0, std::memcmp(fa.depth.data(), fc.depth.data(), depth_bytes));
  // Inside the building every pixel sees something, and the aligned depth covers the colour view.
  int valid = 0;
  for (int v = 0; v < fa.depth_aligned.height(); ++v) {
    for (int u = 0; u < fa.depth_aligned.width(); ++u) valid += !std::isnan(fa.depth_aligned(u, v));
  }
  EXPECT_GT(valid, fa.depth_aligned.width() * fa.depth_aligned.height() / 2);
}

TEST(Renderer, AlignedDepthAgreesWithTheColourCamerasOwnRays) {
  // Noise-free: registering the depth image into the colour camera must reproduce the depth the
  // colour camera's own rays find, up to the 1 mm depth unit, on a tilted wall.
  scenes::Scene scene;
  scene.materials.push_back(scenes::MakeMaterial(scenes::MaterialKind::kPaint, 1));
  scenes::Mesh m;
  m.material = 0;
  m.label = {SemanticClass::kWall, 1, -1, 0};
  m.positions = {{-20.f, -20.f, 1.f}, {20.f, -20.f, 5.f}, {20.f, 20.f, 5.f}, {-20.f, 20.f, 1.f}};
  m.normals.assign(4, Eigen::Vector3f(0.1f, 0, -1).normalized());
  m.uvs.assign(4, Eigen::Vector2f(0, 0));
  m.triangles = {{0, 2, 1}, {0, 3, 2}};
  scene.meshes.push_back(m);
  RenderOptions options;
  options.noise = false;
  const RenderedFrame f = RenderAtIdentity(scene, options);
  int compared = 0;
  for (int v = 100; v < 380; v += 7) {
    for (int u = 100; u < 540; u += 7) {
      if (std::isnan(f.depth_aligned(u, v))) continue;
      EXPECT_NEAR(f.depth_aligned(u, v), f.depth_aligned_gt(u, v), 2e-3) << u << "," << v;
      ++compared;
    }
  }
  EXPECT_GT(compared, 2000);
}

// The fine detail of a colour image's central half in each direction.
std::vector<double> CentralLaplacian(const Image<Rgb8>& c) {
  return testing::GreyLaplacian(c, c.width() / 4, c.height() / 4, 3 * c.width() / 4, 3 * c.height() / 4);
}

TEST(Renderer, AWallSomeTextureRepeatsAlongIsNoCopyOfThisStretch) {
  // A bare-concrete wall 2 m ahead, textured in world metres as the scene builder does, seen
  // without noise from the origin and from k = 1..8 texture repeats (1.5 m each) along it. With
  // one texture every such view is the same image. With the variants, a repeat cell in view
  // takes its counterpart's variant with probability 1/8: the view's 2 x 2 cells give a
  // correlation of the fine detail of 1/4 per coinciding cell and ~0 elsewhere, 1/8 in the
  // mean, with a standard deviation of 0.16 for one k and 0.06 for the mean of eight. The same
  // view again is the same image.
  scenes::Scene scene;
  scene.materials.push_back(scenes::MakeMaterial(scenes::MaterialKind::kBareConcrete, 1));
  const scenes::Material& concrete = scene.materials[0];
  const double repeat = concrete.texel_size_m * concrete.textures.front().width();
  AddFacingPlane(scene, 2.0, -50.0, 50.0, 1);
  scenes::Mesh& wall = scene.meshes[0];
  for (size_t i = 0; i < wall.positions.size(); ++i) {
    wall.uvs[i] = Eigen::Vector2f(static_cast<float>(wall.positions[i].x() / repeat),
                                  static_cast<float>(wall.positions[i].y() / repeat));
  }
  RenderOptions options;
  options.noise = false;
  static const EmbreeDevice device;
  static const WorkerPool pool(2);
  const auto view = [&](const scenes::Scene& s, double x) {
    const Renderer renderer(s, options, device, pool);
    const Pose at(Eigen::Matrix3d::Identity(), Eigen::Vector3d(x, 0.0, 0.0));
    return CentralLaplacian(renderer.Render([&](std::int64_t) { return at; }, 0, 7).colour);
  };
  const std::vector<double> here = view(scene, 0.0);
  EXPECT_GT(testing::Correlation(here, view(scene, 0.0)), 0.999);
  double mean = 0.0;
  for (int k = 1; k <= 8; ++k) mean += testing::Correlation(here, view(scene, k * repeat)) / 8.0;
  EXPECT_LT(mean, 0.125 + 3 * 0.06);
  // What the variants change: with the first texture alone, the stretch one repeat along is a
  // copy.
  scenes::Scene one = scene;
  one.materials[0].textures.resize(1);
  EXPECT_GT(testing::Correlation(view(one, 0.0), view(one, repeat)), 0.99);
}

TEST(NoiseStream, NormalPairsAreIndependentStandardNormals) {
  // 1M pairs from one row key: moments, tails and the correlation within pairs.
  constexpr int kPairs = 1000000;
  std::vector<float> x(2 * kPairs);
  noise::NormalPairs(noise::RowKey(42, 1, 7), 0, kPairs, x.data());
  double sum = 0.0, sum2 = 0.0, sum4 = 0.0, cross = 0.0;
  int beyond2 = 0, beyond3 = 0;
  for (int i = 0; i < 2 * kPairs; ++i) {
    const double v = x[i];
    sum += v;
    sum2 += v * v;
    sum4 += v * v * v * v;
    beyond2 += std::abs(v) > 2.0;
    beyond3 += std::abs(v) > 3.0;
    if (i % 2 == 0) cross += v * x[i + 1];
  }
  const double n = 2.0 * kPairs;
  EXPECT_NEAR(sum / n, 0.0, 0.003);
  EXPECT_NEAR(sum2 / n, 1.0, 0.005);
  EXPECT_NEAR(sum4 / n, 3.0, 0.03);
  EXPECT_NEAR(beyond2 / n, 0.0455, 0.001);
  EXPECT_NEAR(beyond3 / n, 0.0027, 0.0002);
  EXPECT_NEAR(cross / kPairs, 0.0, 0.004);
  // A pair is a pure function of (key, index): any sub-range gives the same numbers.
  std::vector<float> part(2 * 100);
  noise::NormalPairs(noise::RowKey(42, 1, 7), 123456, 100, part.data());
  for (int i = 0; i < 200; ++i) EXPECT_EQ(part[i], x[2 * 123456 + i]);
  // Other rows and streams are other numbers.
  std::vector<float> other(2);
  noise::NormalPairs(noise::RowKey(42, 1, 8), 0, 1, other.data());
  EXPECT_NE(other[0], x[0]);
  noise::NormalPairs(noise::RowKey(42, 2, 7), 0, 1, other.data());
  EXPECT_NE(other[0], x[0]);
}

TEST(NoiseStream, UniformsFillTheUnitInterval) {
  const std::uint64_t key = noise::RowKey(3, 2, 1);
  double sum = 0.0;
  int low = 0;
  constexpr int kDraws = 1000000;
  for (int i = 0; i < kDraws; ++i) {
    const double u = noise::UniformUnit(noise::Bits(key, i));
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    low += u < 0.1;
  }
  EXPECT_NEAR(sum / kDraws, 0.5, 0.002);
  EXPECT_NEAR(static_cast<double>(low) / kDraws, 0.1, 0.002);
}

TEST(Renderer, FramesDoNotDependOnTheThreadCountOrTheBuffersReused) {
  const scenes::FloorPlan plan = scenes::GenerateFloorPlan(scenes::FindPreset("office1").plan);
  const scenes::Scene scene = scenes::BuildScene(plan.model, plan.spaces, {});
  const Trajectory walk = Trajectory::Walk(WalkThroughSpaces(scene), WalkOptions{});
  RenderOptions options;
  options.profile = NamedProfile("d435i-640");
  const EmbreeDevice device;
  const auto pose = [&](std::int64_t t) { return walk.PoseAt(t); };
  const WorkerPool one(1), three(3);
  const Renderer a(scene, options, device, one), b(scene, options, device, three);
  const RenderedFrame fa = a.Render(pose, 7000000000, 5);
  // b renders another frame first into the frame it then reuses.
  RenderedFrame fb;
  b.Render(pose, 2000000000, 9, fb);
  b.Render(pose, 7000000000, 5, fb);
  const auto same = [](const auto& x, const auto& y) {
    return x.width() == y.width() && x.height() == y.height() &&
           std::memcmp(x.data(), y.data(), sizeof(*x.data()) * x.width() * x.height()) == 0;
  };
  EXPECT_TRUE(same(fa.depth, fb.depth));
  EXPECT_TRUE(same(fa.depth_gt, fb.depth_gt));
  EXPECT_TRUE(same(fa.depth_aligned, fb.depth_aligned));
  EXPECT_TRUE(same(fa.depth_aligned_gt, fb.depth_aligned_gt));
  EXPECT_TRUE(same(fa.colour, fb.colour));
  EXPECT_TRUE(same(fa.labels_depth.instance, fb.labels_depth.instance));
  EXPECT_TRUE(same(fa.labels_colour.semantic, fb.labels_colour.semantic));
  EXPECT_TRUE(same(fa.labels_colour.wall_index, fb.labels_colour.wall_index));
  EXPECT_TRUE(same(fa.labels_colour.wall_face, fb.labels_colour.wall_face));
}

}  // namespace
}  // namespace bimslam::sim
