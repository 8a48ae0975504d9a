// bimslam report: statistics over seeds, the paper's tables, heat maps, and output that depends on
// the scores alone.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "bimslam/bench/report.h"
#include "bimslam/bench/sweep.h"
#include "bimslam/core/input_error.h"
#include "support/test_support.h"

namespace bimslam::bench {
namespace {

namespace fs = std::filesystem;
using bimslam::testing::TempDir;
using bimslam::testing::WriteText;
using nlohmann::json;

ReportRun MakeRun(const std::string& scenario, const std::string& mode, int seed, ReportConfig config, double ate,
                  double precision = 0.5, bool failed = false) {
  ReportRun r;
  r.scenario = scenario;
  r.mode = mode;
  r.seed = seed;
  r.config = std::move(config);
  r.failed = failed;
  r.values = {
      {"ate_rmse_m", ate}, {"map_rmse_m", 2.0 * ate},     {"matching_precision", precision},        {"match_rate", 0.8},
      {"matched", 10.0},   {"correct", 10.0 * precision}, {"tracked_fraction", failed ? 0.3 : 0.95}};
  return r;
}

const ReportCell& CellOf(const std::vector<ReportCell>& cells, const std::string& scenario, const std::string& mode,
                         const ReportConfig& config = {}) {
  for (const ReportCell& c : cells) {
    if (c.scenario == scenario && c.mode == mode && c.config == config) return c;
  }
  throw std::runtime_error("no cell " + scenario + " " + mode);
}

TEST(ReportStats, MeanStdAndInterval) {
  const SeedSummary s = SummariseSeeds({1.0, 2.0, 3.0});
  EXPECT_EQ(s.n, 3u);
  EXPECT_DOUBLE_EQ(*s.mean, 2.0);
  EXPECT_DOUBLE_EQ(*s.std, 1.0);
  EXPECT_NEAR(*s.ci95, 4.303 / std::sqrt(3.0), 1e-12);  // t(0.975, 2 dof)
  const SeedSummary one = SummariseSeeds({0.25});
  EXPECT_DOUBLE_EQ(*one.mean, 0.25);
  EXPECT_FALSE(one.std);
  EXPECT_FALSE(one.ci95);
  EXPECT_FALSE(SummariseSeeds({}).mean);
}

TEST(ReportAggregate, FailedRunsLeaveTheAccuracyButCountAndMissingCellsAreCounted) {
  ReportInputs in;
  in.runs = {MakeRun("cs1", "bim", 1, {}, 0.010, 1.0), MakeRun("cs1", "bim", 2, {}, 0.020, 0.5),
             MakeRun("cs1", "bim", 3, {}, 0.900, 0.0, true)};
  in.missing = {{"cs1", "bim", 4, {}, "failed: boom"}};
  // Most runs failed: the ATE is the paper's dash, the precision is still over all runs.
  in.runs.push_back(MakeRun("cs2", "walls", 1, {}, 0.5, 0.2, true));
  in.runs.push_back(MakeRun("cs2", "walls", 2, {}, 0.6, 0.4, true));
  in.runs.push_back(MakeRun("cs2", "walls", 3, {}, 0.01, 0.6));
  const std::vector<ReportCell> cells = AggregateRuns(in);
  ASSERT_EQ(cells.size(), 2u);
  const ReportCell& a = CellOf(cells, "cs1", "bim");
  EXPECT_EQ(a.seeds, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(a.failed_runs, 1u);
  EXPECT_EQ(a.missing, 1u);
  EXPECT_DOUBLE_EQ(*a.metrics.at("ate_rmse_m").mean, 0.015);  // the failed run left out
  EXPECT_EQ(a.metrics.at("ate_rmse_m").n, 2u);
  EXPECT_DOUBLE_EQ(*a.metrics.at("matching_precision").mean, 0.5);  // over every run
  EXPECT_EQ(a.correct, 15);
  EXPECT_EQ(a.matched, 30);
  const ReportCell& b = CellOf(cells, "cs2", "walls");
  EXPECT_FALSE(b.metrics.at("ate_rmse_m").mean);
  EXPECT_NEAR(*b.metrics.at("matching_precision").mean, 0.4, 1e-12);
}

// Two scenarios, walls and bim, a 2 x 2 grid over alpha and tau_p, two seeds.
ReportInputs GridInputs() {
  ReportInputs in;
  for (const std::string s : {"cs1", "office1-1"}) {
    for (const std::string alpha : {"0.5", "0.9"}) {
      for (const std::string tau : {"0.4", "0.77"}) {
        const ReportConfig config = {{"slam.bim.alpha", alpha}, {"slam.bim.tau_p", tau}};
        for (int seed = 1; seed <= 2; ++seed) {
          const double scale = (s == "cs1" ? 1.0 : 2.0) * (alpha == "0.5" ? 1.0 : 1.5) * (tau == "0.4" ? 1.0 : 0.5);
          in.runs.push_back(MakeRun(s, "walls", seed, config, 0.100 * (s == "cs1" ? 1.0 : 2.0) + 0.001 * seed, 0.0));
          in.runs.push_back(MakeRun(s, "bim", seed, config, 0.050 * scale + 0.001 * seed, alpha == "0.5" ? 0.9 : 0.6));
        }
      }
    }
  }
  return in;
}

TEST(ReportTables, AteTableHasThePapersDiffAgainstWalls) {
  const std::map<std::string, std::string> files = MakeReport(GridInputs());
  const json ate = json::parse(files.at("ate.json"));
  ASSERT_EQ(ate.size(), 4u);  // one table per grid point
  const json& first = ate[0];
  EXPECT_EQ(first["config"]["slam.bim.alpha"], "0.5");
  EXPECT_EQ(first["config"]["slam.bim.tau_p"], "0.4");
  const json& cs1 = first["rows"][0];
  EXPECT_EQ(cs1["scenario"], "cs1");
  const double walls = cs1["modes"]["walls"]["mean"], bim = cs1["modes"]["bim"]["mean"];
  EXPECT_NEAR(walls, 0.1015, 1e-12);
  EXPECT_NEAR(bim, 0.0515, 1e-12);
  EXPECT_NEAR(cs1["diff_bim_vs_walls_percent"].get<double>(), 100.0 * (walls - bim) / walls, 1e-9);
  const double other = first["rows"][1]["diff_bim_vs_walls_percent"];
  EXPECT_NEAR(first["mean"]["diff_bim_vs_walls_percent"].get<double>(),
              (cs1["diff_bim_vs_walls_percent"].get<double>() + other) / 2.0, 1e-9);
  EXPECT_NE(files.at("report.md").find("| cs1 | 101.5 ± 0.7 | 51.5 ± 0.7 | +49.3 % |"), std::string::npos)
      << files.at("report.md");
  EXPECT_TRUE(files.count("map_rmse.csv") && files.count("matching.json") && files.count("cells.csv"));
  EXPECT_FALSE(files.count("robustness.csv"));  // no prior was perturbed
}

TEST(ReportHeatMaps, OverTwoSweptKeys) {
  const std::map<std::string, std::string> files = MakeReport(GridInputs());
  const std::string stem = "heatmap-bim-slam_bim_alpha-x-slam_bim_tau_p";
  ASSERT_TRUE(files.count(stem + "-ate-change.png"));
  ASSERT_TRUE(files.count(stem + "-precision.png"));
  EXPECT_EQ(files.at(stem + "-ate-change.png").substr(1, 3), "PNG");
  const json points = json::parse(files.at(stem + ".json"));
  ASSERT_EQ(points.size(), 4u);
  // cs1's bim ATE at (0.5, 0.4) is 0.0515 against its grid mean 0.05 * 0.9375 + 0.0015; office1-1 nearly the same
  // change: both scenarios' changes agree, and their mean is the map's value.
  const double grid_mean = 0.05 * (1.0 + 0.5 + 1.5 + 0.75) / 4.0 + 0.0015;
  EXPECT_NEAR(points[0]["ate_change_percent"].get<double>(), 100.0 * (0.0515 - grid_mean) / grid_mean, 0.3);
  EXPECT_LT(points[1]["ate_change_percent"].get<double>(), points[0]["ate_change_percent"].get<double>());
  EXPECT_NEAR(points[0]["precision_mean"].get<double>(), 0.9, 1e-12);
  EXPECT_NEAR(points[3]["precision_mean"].get<double>(), 0.6, 1e-12);
  EXPECT_NE(files.at("report.md").find("![ATE change](" + stem + "-ate-change.png)"), std::string::npos);
}

TEST(ReportTables, RobustnessAgainstTheNominalPrior) {
  ReportInputs in;
  for (int seed = 1; seed <= 2; ++seed) {
    in.runs.push_back(MakeRun("cs1", "bim", seed, {{"prior.omit", "0"}}, 0.010));
    in.runs.push_back(MakeRun("cs1", "bim", seed, {{"prior.omit", "0.3"}}, 0.015));
    in.runs.push_back(MakeRun("cs1", "bim", seed, {{"prior.omit", "0.2"}}, 0.012));
  }
  const std::map<std::string, std::string> files = MakeReport(in);
  ASSERT_TRUE(files.count("robustness.json"));
  const json r = json::parse(files.at("robustness.json"));
  ASSERT_EQ(r.size(), 1u);
  const json& settings = r[0]["rows"][0]["settings"];
  ASSERT_EQ(settings.size(), 2u);
  EXPECT_EQ(settings[0]["setting"], "omit 0.2");  // in order of the values
  EXPECT_NEAR(settings[0]["rel_err_percent"].get<double>(), 20.0, 1e-9);
  EXPECT_NEAR(settings[1]["rel_err_percent"].get<double>(), 50.0, 1e-9);
}

TEST(ReportOutput, DependsOnTheScoresAloneNotTheirOrder) {
  ReportInputs in = GridInputs();
  const std::map<std::string, std::string> a = MakeReport(in);
  std::reverse(in.runs.begin(), in.runs.end());
  const std::map<std::string, std::string> b = MakeReport(in);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, bytes] : a) EXPECT_EQ(bytes, b.at(name)) << name;
  in.runs[0].values["ate_rmse_m"] += 0.01;
  EXPECT_NE(MakeReport(in).at("ate.csv"), a.at("ate.csv"));
}

TEST(ReportCollect, AFolderOfRunsWithCellRecords) {
  TempDir dir;
  const auto write_run = [&](const std::string& folder, const std::string& alpha, int seed, double ate) {
    const fs::path p = dir.path() / folder;
    fs::create_directories(p);
    WriteText((p / "metrics.json").string(), json({{"scenario", "cs1"},
                                                   {"mode", "bim"},
                                                   {"seed", 100 + seed},
                                                   {"failed", false},
                                                   {"ate_rmse_m", ate},
                                                   {"tracked_fraction", 0.9},
                                                   {"wall_matching", {{"precision", nullptr}}}})
                                                 .dump());
    WriteText((p / "cell.json").string(),
              json({{"seed", seed}, {"grid", {{"slam.bim.alpha", alpha}, {"trajectory.duration_s", "60"}}}}).dump());
  };
  write_run("a/1", "0.5", 1, 0.010);
  write_run("a/2", "0.5", 2, 0.020);
  write_run("b/1", "0.9", 1, 0.030);
  const ReportInputs in = CollectReportInputs(dir.path().string());
  ASSERT_EQ(in.runs.size(), 3u);
  // The constant key says nothing about a cell; the swept one does.
  EXPECT_EQ(in.runs[0].config, (ReportConfig{{"slam.bim.alpha", "0.5"}}));
  EXPECT_EQ(in.runs[1].seed, 2);
  EXPECT_FALSE(in.runs[0].values.count("matching_precision"));
  const std::vector<ReportCell> cells = AggregateRuns(in);
  ASSERT_EQ(cells.size(), 2u);
  EXPECT_NEAR(*CellOf(cells, "cs1", "bim", {{"slam.bim.alpha", "0.5"}}).metrics.at("ate_rmse_m").mean, 0.015, 1e-12);
  EXPECT_THROW(CollectReportInputs(dir.File("nowhere")), InputError);
}

TEST(ReportCollect, ASweepFolderCountsTheCellsWithoutResults) {
  TempDir dir;
  fs::create_directories(dir.path() / "spec");
  WriteText(dir.File("spec/sweep.yaml"), "scenarios: [../default.yaml]\nmodes: [bim]\nseeds: [1, 2]\n");
  fs::copy_file(bimslam::testing::SourcePath("scenarios/default.yaml"), dir.path() / "default.yaml");
  const SweepMatrix m = ExpandSweep(LoadSweepSpec(dir.File("spec/sweep.yaml")));
  const SweepLayout layout{dir.File("out")};
  WriteMatrix(m, layout);
  fs::create_directories(layout.CellDir(m.cells[0]));
  WriteText((fs::path(layout.CellDir(m.cells[0])) / "metrics.json").string(),
            json({{"scenario", "default"}, {"mode", "bim"}, {"failed", false}, {"ate_rmse_m", 0.01}}).dump());
  WriteText((fs::path(layout.CellDir(m.cells[0])) / "cell.json").string(), "{}");
  fs::create_directories(fs::path(layout.FailureRecord(m.cells[1])).parent_path());
  WriteText(layout.FailureRecord(m.cells[1]), json({{"error", "walk: too fast"}}).dump());
  const ReportInputs in = CollectReportInputs(layout.dir);
  ASSERT_EQ(in.runs.size(), 1u);
  EXPECT_EQ(in.runs[0].seed, 1);
  ASSERT_EQ(in.missing.size(), 1u);
  EXPECT_EQ(in.missing[0].seed, 2);
  EXPECT_EQ(in.missing[0].why, "failed: walk: too fast");
  const std::string md = MakeReport(in).at("report.md");
  EXPECT_NE(md.find("default bim seed 2: failed: walk: too fast"), std::string::npos) << md;
  EXPECT_EQ(md.find(layout.dir), std::string::npos) << "no absolute paths in the report";
}

}  // namespace
}  // namespace bimslam::bench
