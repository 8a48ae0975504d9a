#include "bimslam/bim/perturb.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "bimslam/bim/io.h"

namespace bimslam::bim {
namespace {

// A 20-wall model: a grid of walls in both directions.
Model Grid() {
  Model m;
  for (int i = 0; i < 20; ++i) {
    Wall w;
    w.id = "w" + std::to_string(i);
    const double k = i / 2;
    if (i % 2 == 0) {
      w.start = {0, 3.0 * k, 0};
      w.end = {8, 3.0 * k, 0};
    } else {
      w.start = {3.0 * k, 0, 0};
      w.end = {3.0 * k, 8, 0};
    }
    w.normal = Wall::NormalFor(w.start, w.end);
    m.walls.push_back(w);
  }
  return m;
}

std::set<std::string> Ids(const Model& m) {
  std::set<std::string> ids;
  for (const Wall& w : m.walls) ids.insert(w.id);
  return ids;
}

TEST(Omit, RemovesRoundedFractionAndRecordsIt) {
  const Model grid = Grid();
  for (double fraction : {0.0, 0.1, 0.25, 0.33, 0.5, 1.0}) {
    const Model m = Omit(grid, fraction, 42);
    const size_t expected = static_cast<size_t>(std::llround(fraction * 20));
    EXPECT_EQ(m.walls.size(), 20 - expected) << fraction;
    ASSERT_EQ(m.perturbation.size(), 20u);
    size_t omitted = 0;
    for (const WallPerturbation& p : m.perturbation) {
      omitted += p.omitted;
      EXPECT_EQ(m.FindWall(p.id) == nullptr, p.omitted) << p.id;
    }
    EXPECT_EQ(omitted, expected);
  }
}

TEST(Omit, SameSeedSameResultOtherSeedOtherWalls) {
  const Model grid = Grid();
  EXPECT_EQ(ToJson(Omit(grid, 0.3, 7)), ToJson(Omit(grid, 0.3, 7)));
  EXPECT_NE(Ids(Omit(grid, 0.3, 7)), Ids(Omit(grid, 0.3, 8)));
}

TEST(Omit, ChoosesUniformly) {
  // Over many seeds every wall is omitted about fraction of the time: 2000 draws of 5 of 20,
  // each wall expected 500 times, binomial sd ~ 19; 5 sd is a bound a fair draw never breaks.
  const Model grid = Grid();
  std::map<std::string, int> count;
  for (std::uint64_t seed = 0; seed < 2000; ++seed) {
    for (const WallPerturbation& p : Omit(grid, 0.25, seed).perturbation) count[p.id] += p.omitted;
  }
  for (const auto& [id, n] : count) EXPECT_NEAR(n, 500, 5 * 19.4) << id;
}

TEST(Deviate, OffsetsAndAnglesAreWithinBoundsAndMatchTheGeometry) {
  const Model grid = Grid();
  const DeviationLevel level = kSevereDeviation;
  const Model m = Deviate(grid, level.max_offset_m, level.max_angle_rad, 3);
  ASSERT_EQ(m.walls.size(), grid.walls.size());
  double largest_offset = 0.0;
  for (size_t i = 0; i < m.walls.size(); ++i) {
    const Wall& before = grid.walls[i];
    const Wall& after = m.walls[i];
    const WallPerturbation& p = m.perturbation[i];
    EXPECT_EQ(p.id, before.id);
    EXPECT_FALSE(p.omitted);
    EXPECT_LE(std::abs(p.offset), level.max_offset_m);
    EXPECT_LE(std::abs(p.angle), level.max_angle_rad);
    largest_offset = std::max(largest_offset, std::abs(p.offset));
    // The centroid moved by the offset along the old normal, and only that way.
    const Eigen::Vector3d shift = after.centroid() - before.centroid();
    EXPECT_NEAR(shift.dot(before.normal), p.offset, 1e-12);
    EXPECT_NEAR(shift.dot(before.direction()), 0.0, 1e-12);
    // The wall turned by the recorded angle about z.
    const double turned = std::atan2(before.normal.cross(after.normal).z(), before.normal.dot(after.normal));
    EXPECT_NEAR(turned, p.angle, 1e-12);
    EXPECT_NEAR(after.length(), before.length(), 1e-12);
    EXPECT_TRUE(after.Validate().empty());
  }
  EXPECT_GT(largest_offset, 0.5 * level.max_offset_m);  // 20 draws: not all in the lower half
}

TEST(Deviate, SameSeedSameResult) {
  const Model grid = Grid();
  EXPECT_EQ(ToJson(Deviate(grid, 0.2, 0.1, 11)), ToJson(Deviate(grid, 0.2, 0.1, 11)));
  EXPECT_NE(ToJson(Deviate(grid, 0.2, 0.1, 11)), ToJson(Deviate(grid, 0.2, 0.1, 12)));
}

TEST(Perturb, OmitThenDeviateKeepsOneRecordPerOriginalWall) {
  const Model m = Deviate(Omit(Grid(), 0.5, 1), 0.2, 0.05, 2);
  EXPECT_EQ(m.walls.size(), 10u);
  ASSERT_EQ(m.perturbation.size(), 20u);
  for (const WallPerturbation& p : m.perturbation) {
    if (p.omitted) {
      EXPECT_EQ(p.offset, 0.0) << p.id;
    } else {
      EXPECT_NE(p.offset, 0.0) << p.id;
    }
  }
}

}  // namespace
}  // namespace bimslam::bim
