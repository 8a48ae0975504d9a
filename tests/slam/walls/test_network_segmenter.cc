// The segmentation-network model: its error statistics against its settings on label images
// built here (false positives on furniture, misses by size and clutter, the boundary shift),
// that it reads only the semantic class, that it is deterministic per (seed, t_ns) and that its
// region indices carry no identity; and its wall IoU under the defaults on rendered frames of
// the default scenario, against the published figure the defaults are calibrated to.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <set>

#include "bimslam/scenes/builder.h"
#include "bimslam/sim/building.h"
#include "bimslam/sim/renderer.h"
#include "bimslam/slam/walls.h"

namespace bimslam::slam {
namespace {

constexpr int kWidth = 320, kHeight = 240;

struct Box {
  int u0, v0, u1, v1;  // [u0, u1) x [v0, v1)
  int Area() const { return (u1 - u0) * (v1 - v0); }
};

// A label image of unknown class everywhere; boxes are painted on it.
RgbdFrame BlankFrame(std::int64_t t_ns) {
  RgbdFrame f;
  f.t_ns = t_ns;
  f.depth = Image<float>(kWidth, kHeight, std::nanf(""));
  PixelLabels l;
  l.semantic = Image<SemanticClass>(kWidth, kHeight, SemanticClass::kUnknown);
  l.instance = Image<std::uint32_t>(kWidth, kHeight, 0);
  l.wall_index = Image<std::int32_t>(kWidth, kHeight, -1);
  l.wall_face = Image<std::int8_t>(kWidth, kHeight, 0);
  f.labels = std::move(l);
  return f;
}

void Paint(RgbdFrame& f, const Box& b, SemanticClass c, std::uint32_t instance = 0, std::int32_t wall = -1) {
  for (int v = b.v0; v < b.v1; ++v) {
    for (int u = b.u0; u < b.u1; ++u) {
      f.labels->semantic(u, v) = c;
      f.labels->instance(u, v) = instance;
      f.labels->wall_index(u, v) = wall;
      f.labels->wall_face(u, v) = c == SemanticClass::kWall ? 1 : 0;
    }
  }
}

bool IsWallRegion(const Segmentation& s, int u, int v) {
  const int r = s.region(u, v);
  return r >= 0 && s.kinds[r] == RegionKind::kWall;
}

// Pixels of the box (where its own class still shows: `c`) the segmentation calls wall, over
// its pixels of that class.
double WallShare(const Segmentation& s, const RgbdFrame& f, const Box& b, SemanticClass c) {
  int wall = 0, all = 0;
  for (int v = b.v0; v < b.v1; ++v) {
    for (int u = b.u0; u < b.u1; ++u) {
      if (f.labels->semantic(u, v) != c) continue;
      ++all;
      wall += IsWallRegion(s, u, v) ? 1 : 0;
    }
  }
  return all > 0 ? static_cast<double>(wall) / all : 0.0;
}

// A measured rate from n independent trials agrees with p when within three binomial standard
// errors (the tests are seeded, so this either always holds or never: 3 sigma leaves a setting
// that is right a 0.3 % chance of a seed that fails it).
void ExpectRate(int hits, int trials, double p, const std::string& what) {
  const double rate = static_cast<double>(hits) / trials;
  const double tolerance = 3.0 * std::sqrt(p * (1.0 - p) / trials);
  EXPECT_NEAR(rate, p, tolerance) << what << ": " << hits << " of " << trials;
}

std::int64_t FrameTime(int i) { return 1'000'000'000LL + i * 66'666'667LL; }

// ---- error statistics ---------------------------------------------------------------------------

TEST(NetworkSegmenter, FalsePositivesOnWallLikeFurnitureAtTheSetRate) {
  // A wall along the top, and twelve pieces of furniture and board stacks apart from it and
  // from each other (further than any border shift reaches), with loose clutter and pipes the
  // network never calls wall.
  std::vector<Box> planar;
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 4; ++col) planar.push_back({10 + 78 * col, 70 + 55 * row, 50 + 78 * col, 110 + 55 * row});
  }
  const Box loose{290, 5, 315, 60};
  for (const double p : {0.2, 0.5}) {
    NetworkSegmenterOptions o;
    o.false_positive_probability = p;
    const auto segmenter = MakeNetworkSegmenter(o, 7);
    int called = 0, trials = 0, loose_called = 0;
    for (int i = 0; i < 100; ++i) {
      RgbdFrame f = BlankFrame(FrameTime(i));
      Paint(f, {0, 0, 280, 50}, SemanticClass::kWall, 1, 0);
      for (size_t k = 0; k < planar.size(); ++k) {
        Paint(f, planar[k], k % 3 == 0 ? SemanticClass::kBoardStack : SemanticClass::kFurniture, 10 + k);
      }
      Paint(f, loose, i % 2 ? SemanticClass::kClutter : SemanticClass::kPipe, 99);
      const Segmentation s = segmenter->Segment(f, CameraModel{}, std::nullopt);
      for (size_t k = 0; k < planar.size(); ++k) {
        const SemanticClass c = k % 3 == 0 ? SemanticClass::kBoardStack : SemanticClass::kFurniture;
        called += WallShare(s, f, planar[k], c) > 0.5 ? 1 : 0;
        ++trials;
      }
      loose_called += WallShare(s, f, loose, f.labels->semantic(loose.u0, loose.v0)) > 0.5 ? 1 : 0;
    }
    ExpectRate(called, trials, p, "furniture called wall at p = " + std::to_string(p));
    EXPECT_EQ(loose_called, 0);
  }
}

// The documented law, written out independently of the implementation.
double ExpectedMiss(const NetworkSegmenterOptions& o, double image_share, double clutter_share) {
  const double size = std::exp(-image_share / o.small_wall_share);
  return 1.0 - (1.0 - o.miss_probability) * (1.0 - size) * (1.0 - o.clutter_miss_probability * clutter_share);
}

TEST(NetworkSegmenter, MissesGrowAsWallsAreSmallOrClutteredAtTheSetRates) {
  NetworkSegmenterOptions o;
  o.miss_probability = 0.1;
  o.small_wall_share = 0.02;
  o.clutter_miss_probability = 0.6;
  o.false_positive_probability = 0.0;
  const double image = static_cast<double>(kWidth) * kHeight;
  // Four walls per frame in a 2 x 2 grid, 30 px apart: large and clear; small (exactly
  // small_wall_share of the image); or large with loose clutter over their middle quarter.
  struct Family {
    const char* name;
    int width, height;
    bool cluttered;
  };
  for (const Family& family :
       {Family{"large", 120, 80, false}, Family{"small", 48, 32, false}, Family{"cluttered", 120, 80, true}}) {
    const auto segmenter = MakeNetworkSegmenter(o, 3);
    std::vector<Box> walls;
    for (int k = 0; k < 4; ++k) {
      const int u0 = 10 + (k % 2) * 150, v0 = 10 + (k / 2) * 115;
      walls.push_back({u0, v0, u0 + family.width, v0 + family.height});
    }
    int missed = 0, trials = 0;
    double expected = 0.0;
    for (int i = 0; i < 250; ++i) {
      RgbdFrame f = BlankFrame(FrameTime(i));
      for (size_t k = 0; k < walls.size(); ++k) {
        const Box& b = walls[k];
        Paint(f, b, SemanticClass::kWall, 1 + k, k);
        const int qw = family.width / 4, qh = family.height / 4;
        if (family.cluttered) Paint(f, {b.u0 + qw, b.v0 + qh, b.u1 - qw, b.v1 - qh}, SemanticClass::kClutter, 50 + k);
      }
      const Segmentation s = segmenter->Segment(f, CameraModel{}, std::nullopt);
      for (const Box& b : walls) {
        missed += WallShare(s, f, b, SemanticClass::kWall) < 0.5 ? 1 : 0;
        ++trials;
      }
    }
    // The clutter in the middle quarter of the box: a quarter of its pixels.
    const double clutter_share = family.cluttered ? 0.25 : 0.0;
    const double wall_pixels = family.width * family.height * (1.0 - clutter_share);
    expected = ExpectedMiss(o, wall_pixels / image, clutter_share);
    ExpectRate(missed, trials, expected, family.name);
  }
  // The law itself at its landmarks: a wall of small_wall_share misses for its size with
  // probability 1/e; all clutter adds clutter_miss_probability.
  NetworkSegmenterOptions only;
  only.miss_probability = 0.0;
  only.clutter_miss_probability = 0.0;
  EXPECT_NEAR(NetworkMissProbability(only, only.small_wall_share, 0.0), std::exp(-1.0), 1e-12);
  only.small_wall_share = 0.0;  // off
  EXPECT_EQ(NetworkMissProbability(only, 0.001, 0.0), 0.0);
  only.clutter_miss_probability = 0.6;
  EXPECT_NEAR(NetworkMissProbability(only, 0.5, 1.0), 0.6, 1e-12);
}

// Run lengths of the wall region through the middle row and column of the box.
std::pair<int, int> MiddleRuns(const Segmentation& s, const Box& b) {
  int row = 0, column = 0;
  for (int u = 0; u < kWidth; ++u) row += IsWallRegion(s, u, (b.v0 + b.v1) / 2) ? 1 : 0;
  for (int v = 0; v < kHeight; ++v) column += IsWallRegion(s, (b.u0 + b.u1) / 2, v) ? 1 : 0;
  return {row, column};
}

TEST(NetworkSegmenter, BoundaryMovesByAtMostTheSetPixelsAndByEveryShiftUpToIt) {
  NetworkSegmenterOptions o;
  o.miss_probability = 0.0;
  o.small_wall_share = 0.0;
  o.clutter_miss_probability = 0.0;
  o.false_positive_probability = 0.0;
  const Box wall{100, 80, 200, 140};
  for (const int border : {0, 3}) {
    o.border_pixels = border;
    const auto segmenter = MakeNetworkSegmenter(o, 5);
    std::set<int> shifts;
    for (int i = 0; i < 100; ++i) {
      RgbdFrame f = BlankFrame(FrameTime(i));
      Paint(f, wall, SemanticClass::kWall, 1, 0);
      const Segmentation s = segmenter->Segment(f, CameraModel{}, std::nullopt);
      const auto [row, column] = MiddleRuns(s, wall);
      // Eroded or dilated by s pixels, the box is 2 s wider and 2 s taller.
      const int shift = (row - (wall.u1 - wall.u0)) / 2;
      EXPECT_EQ(row - (wall.u1 - wall.u0), 2 * shift) << "frame " << i;
      EXPECT_EQ(column - (wall.v1 - wall.v0), 2 * shift) << "frame " << i;
      shifts.insert(shift);
    }
    // Every shift in [-border, border] turns up in 100 frames (each has probability 1/7).
    std::set<int> expected;
    for (int k = -border; k <= border; ++k) expected.insert(k);
    EXPECT_EQ(shifts, expected) << "border_pixels " << border;
  }
}

// ---- what it reads, and what its output means -----------------------------------------------------

// A frame of walls meeting at a corner, one wall behind a floor-to-ceiling column, furniture,
// board stacks, loose clutter and the floor.
RgbdFrame BusyFrame(std::int64_t t_ns) {
  RgbdFrame f = BlankFrame(t_ns);
  Paint(f, {0, 180, kWidth, kHeight}, SemanticClass::kFloor, 1);
  Paint(f, {0, 20, 120, 180}, SemanticClass::kWall, 2, 0);
  Paint(f, {120, 20, 200, 180}, SemanticClass::kWall, 3, 1);  // meets wall 0 at a corner
  Paint(f, {210, 20, kWidth, 180}, SemanticClass::kWall, 4, 2);
  Paint(f, {250, 20, 265, 180}, SemanticClass::kColumn, 5);  // splits wall 2 in two
  Paint(f, {20, 120, 70, 180}, SemanticClass::kFurniture, 6);
  Paint(f, {140, 130, 190, 180}, SemanticClass::kBoardStack, 7);
  Paint(f, {280, 150, 300, 180}, SemanticClass::kClutter, 8);
  return f;
}

bool SameSegmentation(const Segmentation& a, const Segmentation& b) {
  if (a.kinds != b.kinds || a.region.width() != b.region.width() || a.region.height() != b.region.height())
    return false;
  return std::equal(a.region.data(), a.region.data() + a.region.width() * a.region.height(), b.region.data());
}

TEST(NetworkSegmenter, InstanceAndFaceIdsDoNotChangeItsOutput) {
  const auto segmenter = MakeNetworkSegmenter({}, 11);
  Rng rng(4);
  for (int i = 0; i < 20; ++i) {
    const RgbdFrame f = BusyFrame(FrameTime(i));
    RgbdFrame scrambled = f;
    PixelLabels& l = *scrambled.labels;
    for (int k = 0; k < kWidth * kHeight; ++k) {
      l.instance.data()[k] = static_cast<std::uint32_t>(rng());
      l.wall_index.data()[k] = static_cast<std::int32_t>(UniformIndex(rng, 40)) - 1;
      l.wall_face.data()[k] = static_cast<std::int8_t>(UniformIndex(rng, 3)) - 1;
    }
    EXPECT_TRUE(SameSegmentation(segmenter->Segment(f, CameraModel{}, std::nullopt),
                                 segmenter->Segment(scrambled, CameraModel{}, std::nullopt)))
        << "frame " << i;
  }
}

TEST(NetworkSegmenter, SameSeedAndTimeGiveTheSameOutputWhateverCameBefore) {
  const RgbdFrame f = BusyFrame(FrameTime(3));
  const Segmentation first = MakeNetworkSegmenter({}, 11)->Segment(f, CameraModel{}, std::nullopt);
  const auto used = MakeNetworkSegmenter({}, 11);
  for (int i = 0; i < 5; ++i) used->Segment(BusyFrame(FrameTime(10 + i)), CameraModel{}, std::nullopt);
  EXPECT_TRUE(SameSegmentation(first, used->Segment(f, CameraModel{}, std::nullopt)));
  // Flicker: the same view at other times, or with another seed, comes out otherwise.
  int differing = 0;
  for (int i = 0; i < 10; ++i) {
    differing +=
        SameSegmentation(first, used->Segment(BusyFrame(FrameTime(20 + i)), CameraModel{}, std::nullopt)) ? 0 : 1;
  }
  EXPECT_GE(differing, 8);
  EXPECT_FALSE(SameSegmentation(first, MakeNetworkSegmenter({}, 12)->Segment(f, CameraModel{}, std::nullopt)));
}

TEST(NetworkSegmenter, InstancesAreConnectedPiecesOfTheWallMask) {
  NetworkSegmenterOptions exact;
  exact.border_pixels = 0;
  exact.miss_probability = exact.small_wall_share = exact.clutter_miss_probability = 0.0;
  exact.false_positive_probability = 0.0;
  const RgbdFrame f = BusyFrame(FrameTime(0));
  const Segmentation s = MakeNetworkSegmenter(exact, 1)->Segment(f, CameraModel{}, std::nullopt);
  // The corner's two walls are one instance; the wall behind the column is two; the floor one.
  ASSERT_EQ(s.kinds.size(), 4u);
  EXPECT_EQ(std::count(s.kinds.begin(), s.kinds.end(), RegionKind::kFloor), 1);
  EXPECT_EQ(s.region(60, 60), s.region(160, 60));
  EXPECT_NE(s.region(230, 60), s.region(290, 60));
  EXPECT_NE(s.region(60, 60), s.region(230, 60));
  EXPECT_EQ(s.kinds[s.region(10, 200)], RegionKind::kFloor);
  // Exact: every wall pixel is in a wall region, nothing else is.
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      ASSERT_EQ(IsWallRegion(s, u, v), f.labels->semantic(u, v) == SemanticClass::kWall) << u << ", " << v;
    }
  }
}

TEST(NetworkSegmenter, RegionIndicesCarryNoIdentityAcrossFrames) {
  NetworkSegmenterOptions exact;
  exact.border_pixels = 0;
  exact.miss_probability = exact.small_wall_share = exact.clutter_miss_probability = 0.0;
  const auto segmenter = MakeNetworkSegmenter(exact, 2);
  // Six walls apart from each other; the same view at 50 instants.
  std::vector<Box> walls;
  for (int k = 0; k < 6; ++k) walls.push_back({10 + 52 * k, 40, 50 + 52 * k, 200});
  std::vector<std::set<int>> indices(walls.size());
  std::vector<int> first;
  int reordered = 0;
  for (int i = 0; i < 50; ++i) {
    RgbdFrame f = BlankFrame(FrameTime(i));
    for (size_t k = 0; k < walls.size(); ++k) Paint(f, walls[k], SemanticClass::kWall, 1 + k, k);
    const Segmentation s = segmenter->Segment(f, CameraModel{}, std::nullopt);
    ASSERT_EQ(s.kinds.size(), walls.size());
    std::vector<int> order;
    for (size_t k = 0; k < walls.size(); ++k) {
      order.push_back(s.region(walls[k].u0 + 5, 100));
      indices[k].insert(order.back());
    }
    if (i == 0) first = order;
    reordered += order != first ? 1 : 0;
  }
  // 6! orders: the first one comes back in about 50/720 frames.
  EXPECT_GE(reordered, 45);
  for (size_t k = 0; k < walls.size(); ++k) EXPECT_GE(indices[k].size(), 4u) << "wall " << k;
}

TEST(NetworkSegmenter, NeedsSemanticLabels) {
  RgbdFrame f = BlankFrame(0);
  f.labels.reset();
  EXPECT_THROW(MakeNetworkSegmenter({}, 1)->Segment(f, CameraModel{}, std::nullopt), std::invalid_argument);
}

// ---- calibration ------------------------------------------------------------------------------

struct PixelCounts {
  double tp = 0, fp = 0, fn = 0;
  double Iou() const { return tp / (tp + fp + fn); }
};

// Wall pixels called and missed over a walk's frames (one every step_s, the D435i at 424x240),
// each frame segmented under `seeds` seeds: the benchmark's IoU sums TP, FP and FN over all
// pixels of all frames.
PixelCounts WallPixelCounts(const std::string& preset, const std::string& stage, double step_s, int seeds,
                            const NetworkSegmenterOptions& options) {
  const sim::Building building = sim::LoadBuilding(preset, "", "", 1, preset);
  scenes::SceneOptions scene_options;
  scene_options.seed = 1;
  if (!scenes::ParseStage(stage, &scene_options.stage)) ADD_FAILURE() << "no stage " << stage;
  const scenes::Scene scene = scenes::BuildScene(building.plan, building.spaces, scene_options);
  sim::WalkOptions walk;
  walk.peak_turn_rate = 1.5;
  const sim::Trajectory trajectory = sim::WalkScene(scene, {}, walk, 20.0, 120.0);
  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(2);
  sim::RenderOptions render;
  render.profile = sim::NamedProfile("d435i-424");
  const sim::Renderer renderer(scene, render, device, pool);
  PixelCounts counts;
  const auto step_ns = static_cast<std::int64_t>(step_s * 1e9);
  for (std::int64_t t = trajectory.start_ns(); t < trajectory.end_ns(); t += step_ns) {
    const RgbdFrame f = renderer.Render([&](std::int64_t at) { return trajectory.PoseAt(at); }, t, 1).ToRgbdFrame();
    for (int seed = 0; seed < seeds; ++seed) {
      const Segmentation s =
          MakeNetworkSegmenter(options, 100 + seed)->Segment(f, renderer.colour_camera(), std::nullopt);
      for (int v = 0; v < s.region.height(); ++v) {
        for (int u = 0; u < s.region.width(); ++u) {
          const bool truth = f.labels->semantic(u, v) == SemanticClass::kWall, called = IsWallRegion(s, u, v);
          counts.tp += truth && called;
          counts.fp += !truth && called;
          counts.fn += truth && !called;
        }
      }
    }
  }
  return counts;
}

// The defaults are calibrated to EMSANet's wall IoU on the ScanNet 2D semantic label benchmark,
// 0.827 (see walls.h), on frames like the benchmark's: furnished rooms (the two finished offices
// and the furnished construction site), a frame every 2 s of a 20 m walk each, each segmented
// under 16 seeds. A whole merged wall segment missed takes much of a frame's wall, so the IoU
// varies from seed to seed: with 8 seeds its estimate spread by 0.009 (sd over four sets of
// seeds), with 16 by about 0.0065, so +-0.02 is three of those. On the default scenario's early
// construction site, with little furniture and large clear walls, the same defaults do better,
// as a network would.
TEST(NetworkSegmenter, DefaultsGiveThePublishedWallIouOnFurnishedRooms) {
  constexpr int kSeeds = 16;
  PixelCounts furnished;
  for (const auto& [preset, stage] : std::vector<std::pair<std::string, std::string>>{
           {"office1", "finished"}, {"office2", "finished"}, {"cs3-furn", "cs-furn"}}) {
    const PixelCounts c = WallPixelCounts(preset, stage, 2.0, kSeeds, {});
    std::cout << preset << ": wall IoU " << c.Iou() << " (FP " << c.fp / (c.tp + c.fp) << " of the called, FN "
              << c.fn / (c.tp + c.fn) << " of the walls)\n";
    furnished.tp += c.tp;
    furnished.fp += c.fp;
    furnished.fn += c.fn;
  }
  const PixelCounts site = WallPixelCounts("cs1", "cs-early", 2.0, kSeeds, {});
  std::cout << "furnished rooms: wall IoU " << furnished.Iou() << " (FP "
            << furnished.fp / (furnished.tp + furnished.fp) << ", FN " << furnished.fn / (furnished.tp + furnished.fn)
            << "); the default scenario's site: " << site.Iou() << "\n";
  EXPECT_NEAR(furnished.Iou(), 0.827, 0.02);
  EXPECT_GT(site.Iou(), furnished.Iou());
}

}  // namespace
}  // namespace bimslam::slam
