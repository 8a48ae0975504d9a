#include "bimslam/bench/sequence.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "bimslam/bench/runner.h"
#include "bimslam/bench/scenario.h"
#include "bimslam/scenes/builder.h"
#include "bimslam/scenes/floor_plan.h"
#include "support/test_support.h"

namespace bimslam::bench {
namespace {

// A round of one room sees its four walls and none beyond them (the others are behind its walls
// or out of range), and the room is the only space walked through.
TEST(DescribeSequence, RoundOfOneRoom) {
  const scenes::FloorPlan plan = scenes::GenerateFloorPlan(scenes::FindPreset("office1").plan);
  const scenes::Scene scene = scenes::BuildScene(plan.model, plan.spaces, {});
  const sim::Trajectory walk = sim::Trajectory::Walk(sim::WalkThroughSpaces(scene, {"room 1"}), sim::WalkOptions{});
  const SequenceStats q = DescribeSequence(plan.model, plan.spaces, walk, ViewOf(sim::NamedProfile("d435i-848")));
  // Room 1's walls: the facade pieces south and west of it, the corridor wall north and the
  // partition east; each within 4 m of some point of the round.
  const scenes::Space& room = plan.spaces[0];
  ASSERT_EQ(room.name, "room 1");
  std::vector<std::string> bounding;
  for (const bim::Wall& w : plan.model.walls) {
    const Eigen::Vector2d a = w.start.head<2>(), b = w.end.head<2>();
    const Eigen::Vector2d mid = 0.5 * (a + b);
    const bool along_x = std::abs(a.y() - b.y()) < 1e-9;
    const double gap = along_x ? std::min(std::abs(mid.y() - room.min.y()), std::abs(mid.y() - room.max.y()))
                               : std::min(std::abs(mid.x() - room.min.x()), std::abs(mid.x() - room.max.x()));
    const bool spans = along_x
                           ? std::max(a.x(), b.x()) > room.min.x() + 0.5 && std::min(a.x(), b.x()) < room.max.x() - 0.5
                           : std::max(a.y(), b.y()) > room.min.y() + 0.5 && std::min(a.y(), b.y()) < room.max.y() - 0.5;
    if (gap <= 0.5 * w.thickness + 1e-6 && spans) bounding.push_back(w.id);
  }
  ASSERT_EQ(bounding.size(), 4u);
  EXPECT_EQ(q.walls_in_view, bounding);
  EXPECT_EQ(q.spaces, std::vector<std::string>{"room 1"});
  EXPECT_DOUBLE_EQ(q.area_m2, room.Area());
  EXPECT_DOUBLE_EQ(q.path_length_m, walk.PathLength());
}

// The first three header lines of a paper scenario give the paper's row, the fourth the
// simulated one; the test holds the files to both: the spaces are the paper's, and the
// simulated row is what the walk covers.
TEST(PaperScenarios, WalksCoverWhatTheirHeadersSay) {
  const std::filesystem::path dir = bimslam::testing::SourcePath("scenarios/paper");
  size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    ++files;
    std::ifstream in(entry.path());
    std::stringstream text;
    text << in.rdbuf();
    const std::string header = text.str();
    std::smatch paper, simulated;
    ASSERT_TRUE(std::regex_search(header, paper, std::regex(R"(: (\d+) visible walls,\n# (\d+) spaces, (\d+) m2)")))
        << entry.path();
    ASSERT_TRUE(std::regex_search(
        header, simulated,
        std::regex(R"(Simulated \(`bimslam run --sequences`\): (\d+) walls in view, (\d+) spaces, (\d+) m2)")))
        << entry.path();
    const SequenceStats q = DescribeScenario(LoadScenario(entry.path().string()));
    EXPECT_EQ(q.spaces.size(), std::stoul(paper[2])) << entry.path();
    EXPECT_EQ(q.walls_in_view.size(), std::stoul(simulated[1])) << entry.path();
    EXPECT_EQ(q.spaces.size(), std::stoul(simulated[2])) << entry.path();
    EXPECT_NEAR(q.area_m2, std::stod(simulated[3]), 0.5) << entry.path();
  }
  EXPECT_EQ(files, 11u);  // the paper's eleven sequences
}

TEST(Scenario, NamedSpacesAreChecked) {
  bimslam::testing::ExpectInputError(
      [] {
        ParseScenario("building: {preset: cs1}\ntrajectory: {waypoints: [[1, 1], [2, 2]], spaces: [corridor]}\n",
                      "s.yaml");
      },
      "s.yaml", 2, "trajectory.spaces", "not both", "waypoints and spaces");
  const Scenario s = ParseScenario("building: {preset: office1}\ntrajectory: {spaces: [corridor, lobby]}\n", "s.yaml");
  bimslam::testing::ExpectInputError([&] { DescribeScenario(s); }, "s.yaml", 0, "trajectory.spaces",
                                     "no space 'lobby' in the building (spaces: room 1, room 2, room 3, corridor)",
                                     "lobby");
}

}  // namespace
}  // namespace bimslam::bench
