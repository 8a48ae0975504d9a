// Sweeps: the spec's strictness, its expansion into cells with stable ids, matrix.json, the
// sbatch script's parts, and a cell's results written whole or not at all.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "bimslam/bench/sweep.h"
#include "bimslam/core/input_error.h"
#include "support/test_support.h"

namespace bimslam::bench {
namespace {

namespace fs = std::filesystem;
using bimslam::testing::ExpectInputError;
using bimslam::testing::SourcePath;
using bimslam::testing::TempDir;
using bimslam::testing::WriteText;

// A spec beside a copy of the default scenario, as a user keeps them.
struct SpecFolder {
  TempDir dir;
  SpecFolder() {
    fs::create_directories(dir.path() / "sweeps");
    fs::copy_file(SourcePath("scenarios/default.yaml"), dir.path() / "default.yaml");
    fs::copy_file(SourcePath("scenarios/default.yaml"), dir.path() / "other.yaml");
  }
  std::string Spec(const std::string& text) const {
    const std::string path = dir.File("sweeps/spec.yaml");
    WriteText(path, text);
    return path;
  }
};

const char* const kExample =
    "scenarios: [../default.yaml]\n"
    "modes: [walls, bim]\n"
    "seeds: [1, 2, 3]\n"
    "set: {trajectory.duration_s: 60}\n"
    "grid: {slam.bim.alpha: [0.5, 0.7, 0.9], slam.bim.tau_p: [0.4, 0.77]}\n";

TEST(SweepSpec, TheIssueExampleParses) {
  const SpecFolder f;
  const SweepSpec spec = LoadSweepSpec(f.Spec(kExample));
  ASSERT_EQ(spec.scenarios.size(), 1u);
  EXPECT_EQ(spec.scenarios[0].path, (f.dir.path() / "default.yaml").string());  // relative to the spec
  EXPECT_EQ(spec.modes, (std::vector<std::string>{"walls", "bim"}));
  EXPECT_EQ(spec.seeds, (std::vector<int>{1, 2, 3}));
  ASSERT_EQ(spec.set.size(), 1u);
  EXPECT_EQ(spec.set[0].Assignment(), "trajectory.duration_s=60");
  ASSERT_EQ(spec.grid.size(), 2u);
  EXPECT_EQ(spec.grid[0].key, "slam.bim.alpha");
  ASSERT_EQ(spec.grid[0].values.size(), 3u);
  EXPECT_EQ(spec.grid[0].values[1].value, "0.7");
  EXPECT_EQ(spec.grid[1].values[1].value, "0.77");
}

TEST(SweepSpec, SeedsDefaultToOneAndListValuesKeepTheirShape) {
  const SpecFolder f;
  const SweepSpec spec =
      LoadSweepSpec(f.Spec("scenarios: [../default.yaml]\nmodes: [bim]\n"
                           "grid:\n  prior.deviate: [moderate, [0.1, 2]]\n"));
  EXPECT_EQ(spec.seeds, std::vector<int>{1});
  ASSERT_EQ(spec.grid.size(), 1u);
  EXPECT_EQ(spec.grid[0].values[1].Assignment(), "prior.deviate=[0.1, 2]");
  EXPECT_EQ(spec.grid[0].values[1].line, 4);
}

TEST(SweepSpec, MalformedSpecsNameFileLineAndKey) {
  const SpecFolder f;
  const std::string path = f.dir.File("sweeps/spec.yaml");
  const auto expect = [&](const std::string& text, int line, const std::string& key, const std::string& words) {
    f.Spec(text);
    ExpectInputError([&] { LoadSweepSpec(path); }, path, line, key, words, text);
  };
  expect("scenarios: [../default.yaml]\nmodes: [bim]\nsed: [1]\n", 3, "sed", "unknown key");
  expect("scenarios: [../default.yaml]\nmodes: [bim]\ngrid: {}\n", 3, "grid", "empty");
  expect("scenarios: [../default.yaml]\nmodes: [bim]\ngrid:\n  slam.bim.alpha: []\n", 4, "grid.slam.bim.alpha",
         "empty");
  expect("scenarios: [../default.yaml]\nmodes: [bim]\ngrid:\n  slam.bim.alpha: 0.5\n", 4, "grid.slam.bim.alpha",
         "must be a list");
  expect("scenarios: [../default.yaml]\nmodes: [bim]\nseeds: [1, two]\n", 3, "seeds", "an integer");
  expect("scenarios: [../default.yaml]\nmodes: [bim]\nseeds: [0]\n", 3, "seeds", ">= 1");
  expect("scenarios: [../default.yaml]\nmodes: bim\n", 2, "modes", "must be a list");
  expect("scenarios: [../default.yaml]\nmodes: []\n", 2, "modes", "must not be empty");
  expect("modes: [bim]\n", 0, "scenarios", "missing");
  expect("scenarios: [../default.yaml]\nmodes: [bim]\nset: [a, b]\n", 3, "set", "must be a mapping");
  expect("scenarios: [../default.yaml]\nmodes: [bim]\nset: {slam.bim.alpha: 0.5}\ngrid: {slam.bim.alpha: [0.6]}\n", 4,
         "grid.slam.bim.alpha", "also in set");
  expect("scenarios: [../default.yaml]\nmodes: [bim]\ngrid: {slam.bim.alpha: [0.5, 0.5]}\n", 3, "grid.slam.bim.alpha",
         "twice");
}

TEST(SweepExpand, CellsAreTheCartesianProductInOrder) {
  const SpecFolder f;
  const SweepMatrix m = ExpandSweep(LoadSweepSpec(f.Spec(kExample)));
  ASSERT_EQ(m.cells.size(), 1u * 6u * 2u * 3u);  // scenarios x grid points x modes x seeds
  EXPECT_EQ(m.keys, (std::vector<std::string>{"slam.bim.alpha", "slam.bim.tau_p"}));
  std::set<std::string> ids;
  for (size_t i = 0; i < m.cells.size(); ++i) {
    EXPECT_EQ(m.cells[i].index, i);
    ids.insert(m.cells[i].id);
  }
  EXPECT_EQ(ids.size(), m.cells.size());
  // Seeds fastest, then modes, then the grid's last axis.
  EXPECT_EQ(m.cells[0].mode, "walls");
  EXPECT_EQ(m.cells[1].seed, 2);
  EXPECT_EQ(m.cells[1].run_index(), 1);
  EXPECT_EQ(m.cells[3].mode, "bim");
  EXPECT_EQ(m.cells[6].grid,
            (std::vector<std::pair<std::string, std::string>>{{"slam.bim.alpha", "0.5"}, {"slam.bim.tau_p", "0.77"}}));
  EXPECT_EQ(m.cells[6].overrides,
            (std::vector<std::string>{"trajectory.duration_s=60", "slam.bim.alpha=0.5", "slam.bim.tau_p=0.77"}));
  EXPECT_EQ(m.cells[0].scenario_name, "default");
}

TEST(SweepExpand, IdsAreStableAndNameTheirCell) {
  const SpecFolder f;
  const SweepMatrix a = ExpandSweep(LoadSweepSpec(f.Spec(kExample)));
  // The same cells from a spec that lists the grid's keys the other way round: the same ids.
  const SweepMatrix b = ExpandSweep(LoadSweepSpec(
      f.Spec("scenarios: [../default.yaml]\nmodes: [bim, walls]\nseeds: [3, 2, 1]\nset: {trajectory.duration_s: 60}\n"
             "grid: {slam.bim.tau_p: [0.77, 0.4], slam.bim.alpha: [0.9, 0.7, 0.5]}\n")));
  std::set<std::string> ids_a, ids_b;
  for (const SweepCell& c : a.cells) ids_a.insert(c.id);
  for (const SweepCell& c : b.cells) ids_b.insert(c.id);
  EXPECT_EQ(ids_a, ids_b);
  EXPECT_EQ(a.cells[0].id.rfind("default-walls-seed1-", 0), 0u) << a.cells[0].id;
  EXPECT_EQ(a.cells[0].id.size(), std::string("default-walls-seed1-").size() + 8);
  // Any other fixed override makes other cells.
  const std::string changed =
      SweepCellId("default", "walls", 1, {"trajectory.duration_s=30", "slam.bim.alpha=0.5", "slam.bim.tau_p=0.4"});
  EXPECT_EQ(ids_a.count(changed), 0u);
  EXPECT_EQ(SweepCellId("x", "external:orbslam3", 1, {}).find(':'), std::string::npos);
}

TEST(SweepExpand, ScenarioErrorsPointAtTheSpecLine) {
  const SpecFolder f;
  const std::string path = f.dir.File("sweeps/spec.yaml");
  const auto expect = [&](const std::string& text, int line, const std::string& key, const std::string& words) {
    f.Spec(text);
    ExpectInputError([&] { ExpandSweep(LoadSweepSpec(path)); }, path, line, key, words, text);
  };
  // A value of the wrong type for the scenario schema: the value's own line.
  expect("scenarios: [../default.yaml]\nmodes: [bim]\ngrid:\n  slam.bim.alpha:\n    - 0.5\n    - high\n", 6,
         "slam.bim.alpha", "must be a number");
  // A key the scenario schema does not know.
  expect("scenarios: [../default.yaml]\nmodes: [bim]\nset:\n  slam.bim.alpah: 0.5\n", 4, "slam.bim.alpah",
         "unknown key");
  expect("scenarios: [../missing.yaml]\nmodes: [bim]\n", 1, "scenarios", "no scenario file");
  expect("scenarios: [../default.yaml]\nmodes: [bim, slam]\n", 2, "modes", "unknown mode 'slam'");
  // Two files whose scenarios share a name would share cells.
  expect("scenarios:\n  - ../default.yaml\n  - ../other.yaml\nmodes: [bim]\n", 3, "scenarios", "share the name");
}

TEST(SweepMatrix, JsonRoundTrip) {
  const SpecFolder f;
  const SweepMatrix m = ExpandSweep(LoadSweepSpec(f.Spec(kExample)));
  const SweepMatrix back = ParseMatrixJson(MatrixJson(m), "matrix.json");
  EXPECT_EQ(back.spec, m.spec);
  EXPECT_EQ(back.keys, m.keys);
  EXPECT_EQ(back.set, m.set);
  ASSERT_EQ(back.cells.size(), m.cells.size());
  for (size_t i = 0; i < m.cells.size(); ++i) {
    EXPECT_EQ(back.cells[i].id, m.cells[i].id);
    EXPECT_EQ(back.cells[i].scenario, m.cells[i].scenario);
    EXPECT_EQ(back.cells[i].mode, m.cells[i].mode);
    EXPECT_EQ(back.cells[i].seed, m.cells[i].seed);
    EXPECT_EQ(back.cells[i].grid, m.cells[i].grid);
    EXPECT_EQ(back.cells[i].overrides, m.cells[i].overrides);
  }
  EXPECT_EQ(MatrixJson(back), MatrixJson(m));
  ExpectInputError([] { ParseMatrixJson("{\"format\": \"other\"}", "m.json"); }, "m.json", 0, "format",
                   "not a sweep matrix", "wrong format");
}

TEST(SweepSlurm, ArrayScriptAndJobId) {
  EXPECT_EQ(ArraySpec({0, 1, 2, 3}), "0-3");
  EXPECT_EQ(ArraySpec({1, 3, 5}), "1,3,5");
  EXPECT_EQ(ArraySpec({0, 1, 2, 7, 9, 10}), "0-2,7,9-10");
  SlurmOptions options;
  options.sbatch_options = {"--partition=debug", "--time=01:00:00"};
  options.cpus_per_task = 2;
  const std::string script = SbatchScript(SweepLayout{"/data/sweep"}, "/opt/bimslam", {1, 3}, options);
  EXPECT_NE(script.find("#SBATCH --array=1,3\n"), std::string::npos) << script;
  EXPECT_NE(script.find("#SBATCH --cpus-per-task=2\n"), std::string::npos) << script;
  EXPECT_NE(script.find("#SBATCH --partition=debug\n#SBATCH --time=01:00:00\n"), std::string::npos) << script;
  EXPECT_NE(script.find("#SBATCH --output=/data/sweep/logs/slurm-%A_%a.log\n"), std::string::npos) << script;
  EXPECT_NE(script.find("'/opt/bimslam' sweep-cell '/data/sweep/matrix.json' --index \"$SLURM_ARRAY_TASK_ID\""),
            std::string::npos)
      << script;
  EXPECT_EQ(ParseSbatchJobId("1234\n"), "1234");
  EXPECT_EQ(ParseSbatchJobId("1234;cluster\n"), "1234");
  EXPECT_EQ(ParseSbatchJobId("Submitted batch job 77\n"), "77");
  EXPECT_EQ(ParseSbatchJobId("sbatch: error: invalid partition\n"), std::nullopt);
}

TEST(SweepCellRun, AFailedCellLeavesNoResultAndARecord) {
  const SpecFolder f;
  // Too long a walk for the time: the scenario reads, the run fails when it builds the walk.
  const SweepMatrix m = ExpandSweep(LoadSweepSpec(f.Spec(
      "scenarios: [../default.yaml]\nmodes: [bim]\nset: {trajectory.duration_s: 2, trajectory.path_length_m: 20}\n")));
  const SweepLayout layout{f.dir.File("out")};
  WriteMatrix(m, layout);
  EXPECT_THROW(RunSweepCell(m, 0, layout, 1), InputError);
  EXPECT_FALSE(fs::exists(layout.CellDir(m.cells[0])));
  EXPECT_FALSE(fs::exists(layout.PartialDir(m.cells[0])));
  ASSERT_TRUE(fs::exists(layout.FailureRecord(m.cells[0])));
  EXPECT_NE(bimslam::testing::ReadText(layout.FailureRecord(m.cells[0])).find("handheld"), std::string::npos);
  EXPECT_EQ(UnfinishedCells(m, layout), std::vector<size_t>{0});
  ExpectInputError([&] { RunSweepCell(m, 5, layout, 1); }, layout.Matrix(), 0, "--index", "no cell 5", "index");
}

TEST(SweepCellRun, APartialFolderIsNotAResult) {
  const SpecFolder f;
  const SweepMatrix m =
      ExpandSweep(LoadSweepSpec(f.Spec("scenarios: [../default.yaml]\nmodes: [bim]\nseeds: [1, 2]\n")));
  const SweepLayout layout{f.dir.File("out")};
  WriteMatrix(m, layout);
  // What a cell killed while writing leaves: its partial folder, even with a metrics.json.
  fs::create_directories(layout.PartialDir(m.cells[1]));
  WriteText((fs::path(layout.PartialDir(m.cells[1])) / "metrics.json").string(), "{\"ate_rmse_m\": 0.1");
  // A finished cell: its folder with cell.json.
  fs::create_directories(layout.CellDir(m.cells[0]));
  WriteText((fs::path(layout.CellDir(m.cells[0])) / "cell.json").string(), "{}\n");
  EXPECT_TRUE(layout.Done(m.cells[0]));
  EXPECT_FALSE(layout.Done(m.cells[1]));
  EXPECT_EQ(UnfinishedCells(m, layout), std::vector<size_t>{1});
  EXPECT_EQ(RunSweepCell(m, 0, layout, 1), CellOutcome::kSkipped);
}

}  // namespace
}  // namespace bimslam::bench
