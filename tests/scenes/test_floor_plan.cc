#include "bimslam/scenes/floor_plan.h"

#include <gtest/gtest.h>

#include <queue>
#include <set>

#include "bimslam/core/input_error.h"
#include "scene_test_support.h"

namespace bimslam::scenes {
namespace {

// Spaces joined by doors (-1 is the outside); every space must be reachable from outside.
std::set<int> ReachableFromOutside(const FloorPlan& plan) {
  std::map<int, std::set<int>> graph;
  for (const bim::Wall& w : plan.model.walls) {
    for (const bim::Opening& o : w.openings) {
      if (o.kind != bim::OpeningKind::kDoor) continue;
      const Eigen::Vector3d centre = w.start + (o.offset + o.width / 2) * w.direction();
      const double reach = w.thickness / 2 + 0.3;
      const int a = testing::SpaceAt(plan.spaces, (centre + reach * w.normal).head<2>());
      const int b = testing::SpaceAt(plan.spaces, (centre - reach * w.normal).head<2>());
      graph[a].insert(b);
      graph[b].insert(a);
    }
  }
  std::set<int> seen = {-1};
  std::queue<int> open;
  open.push(-1);
  while (!open.empty()) {
    const int s = open.front();
    open.pop();
    for (int next : graph[s]) {
      if (seen.insert(next).second) open.push(next);
    }
  }
  return seen;
}

void ExpectRealisticPlan(const FloorPlan& plan, const FloorPlanOptions& options) {
  EXPECT_EQ(plan.spaces.size(), static_cast<size_t>(options.spaces));
  EXPECT_TRUE(plan.model.Validate().empty());
  for (const Space& s : plan.spaces) {
    const Eigen::Vector2d size = s.max - s.min;
    if (s.corridor) {
      EXPECT_GE(size.minCoeff(), 1.2 - 0.3 - 1e-9) << s.name;  // centre lines 1.2-2.0 m apart
      EXPECT_LE(size.minCoeff(), 2.0) << s.name;
    } else {
      EXPECT_GE(size.minCoeff(), 2.5 - 1e-9) << s.name;
    }
  }
  for (const bim::Wall& w : plan.model.walls) {
    EXPECT_GE(w.thickness, 0.10);
    EXPECT_LE(w.thickness, 0.30);
    EXPECT_GE(w.height, 2.6);
    EXPECT_LE(w.height, 3.2);
    for (const bim::Opening& o : w.openings) {
      if (o.kind == bim::OpeningKind::kDoor) {
        EXPECT_NEAR(o.width, 0.9, 0.1);
        EXPECT_NEAR(o.height, 2.1, 1e-12);
        EXPECT_EQ(o.sill, 0.0);
      }
    }
  }
  const std::set<int> reachable = ReachableFromOutside(plan);
  for (int i = 0; i < options.spaces; ++i) EXPECT_TRUE(reachable.count(i)) << "space " << i;
}

TEST(FloorPlan, PresetsMatchThePapersEnvironments) {
  // Walls and spaces of the paper's Table "Summary of evaluation sequences"; the table gives
  // office1 and office2 as 10-12 visible walls, so those are "at least".
  const std::map<std::string, std::pair<int, int>> paper = {
      {"office1", {12, 4}}, {"office2", {10, 4}}, {"cs1", {16, 5}}, {"cs2-mid", {17, 5}}, {"cs3-furn", {13, 4}}};
  const std::map<std::string, double> area = {
      {"office1", 113}, {"office2", 168}, {"cs1", 48}, {"cs2-mid", 68}, {"cs3-furn", 95}};
  for (const Preset& p : Presets()) {
    for (std::uint64_t seed = 0; seed < 10; ++seed) {
      FloorPlanOptions options = p.plan;
      options.seed = seed;
      const FloorPlan plan = GenerateFloorPlan(options);
      const auto [walls, spaces] = paper.at(p.name);
      if (p.name.rfind("office", 0) == 0) {
        EXPECT_GE(static_cast<int>(plan.model.walls.size()), walls - 1) << p.name;
      } else {
        EXPECT_NEAR(static_cast<int>(plan.model.walls.size()), walls, 1) << p.name;
      }
      EXPECT_EQ(static_cast<int>(plan.spaces.size()), spaces) << p.name;
      Scene scene;
      scene.plan = plan.model;
      EXPECT_NEAR(scene.FloorArea(), area.at(p.name), 0.1 * area.at(p.name)) << p.name;
      ExpectRealisticPlan(plan, options);
    }
  }
}

TEST(FloorPlan, ManyShapesAndSeedsAreRealistic) {
  for (int spaces = 1; spaces <= 7; ++spaces) {
    for (std::uint64_t seed = 0; seed < 8; ++seed) {
      FloorPlanOptions options;
      options.area_m2 = 25.0 * spaces + 20.0;
      options.spaces = spaces;
      options.walls = 3 * spaces + 4;
      options.seed = seed;
      const FloorPlan plan = GenerateFloorPlan(options);
      EXPECT_EQ(plan.model.walls.size(), static_cast<size_t>(options.walls)) << spaces;
      ExpectRealisticPlan(plan, options);
    }
  }
}

TEST(FloorPlan, SameSeedSamePlanOtherSeedOtherPlan) {
  FloorPlanOptions options = FindPreset("office1").plan;
  const auto a = GenerateFloorPlan(options), b = GenerateFloorPlan(options);
  ASSERT_EQ(a.model.walls.size(), b.model.walls.size());
  for (size_t i = 0; i < a.model.walls.size(); ++i) EXPECT_EQ(a.model.walls[i].end, b.model.walls[i].end);
  options.seed += 1;
  const auto c = GenerateFloorPlan(options);
  bool differs = false;
  for (size_t i = 0; i < a.model.walls.size() && i < c.model.walls.size(); ++i) {
    differs = differs || a.model.walls[i].end != c.model.walls[i].end;
  }
  EXPECT_TRUE(differs);
}

TEST(FloorPlan, ImpossibleRequestsAreErrors) {
  FloorPlanOptions options;
  options.area_m2 = 20.0;
  options.spaces = 40;
  options.walls = 150;
  EXPECT_THROW(GenerateFloorPlan(options), InputError);
  options = FloorPlanOptions{};
  options.walls = 5;  // 4 spaces need more walls than that
  EXPECT_THROW(GenerateFloorPlan(options), InputError);
  options = FloorPlanOptions{};
  options.area_m2 = -3;
  EXPECT_THROW(GenerateFloorPlan(options), InputError);
  EXPECT_THROW(FindPreset("office9"), InputError);
}

}  // namespace
}  // namespace bimslam::scenes
