// The bimslam executable end to end: exit codes, messages and files, as a user meets them.
#include <gtest/gtest.h>

#include "bimslam/bim/io.h"
#include "bimslam/core/trajectory_io.h"
#include "support/test_support.h"

namespace bimslam {
namespace {

using testing::ReadText;
using testing::RunCommand;
using testing::SharedData;
using testing::SourcePath;
using testing::TempDir;
using testing::WriteText;

const std::string kCli = BIMSLAM_CLI;
const std::string kDemo = SourcePath("scenarios/bim/demo-site.json");

TEST(Cli, VersionAndHelp) {
  const auto version = RunCommand(kCli + " --version");
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_NE(version.out.find("bimslam 0."), std::string::npos) << version.out;
  for (const char* command :
       {"", " bim", " bim info", " bim convert", " bim plan", " bim perturb", " sweep", " sweep-cell", " report"}) {
    const auto help = RunCommand(kCli + command + " --help");
    EXPECT_EQ(help.exit_code, 0) << command;
    EXPECT_NE(help.out.find("Usage"), std::string::npos) << command;
  }
  EXPECT_NE(RunCommand(kCli).exit_code, 0);  // a subcommand is required
}

TEST(Cli, InfoTableAndJson) {
  const auto info = RunCommand(kCli + " bim info " + kDemo);
  ASSERT_EQ(info.exit_code, 0) << info.err;
  EXPECT_NE(info.out.find("walls    7 loaded, 0 skipped"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("W05"), std::string::npos);
  const auto json = RunCommand(kCli + " bim info --json " + kDemo);
  ASSERT_EQ(json.exit_code, 0) << json.err;
  const bim::Model parsed = bim::ParseJson(json.out, "stdout");
  EXPECT_EQ(bim::ToJson(parsed), bim::ToJson(bim::LoadJson(kDemo)));
  EXPECT_NE(json.out.find("\"centroid\""), std::string::npos);
}

TEST(Cli, InfoListsSkippedWallsOfARealModel) {
  const std::string path = SharedData("ifc/AC20-FZK-Haus.ifc");
  BIMSLAM_REQUIRE_SHARED(path);
  const auto info = RunCommand(kCli + " bim info " + path);
  ASSERT_EQ(info.exit_code, 0) << info.err;
  const bim::Model model = bim::LoadIfc(path);
  for (const auto& s : model.skipped) {
    EXPECT_NE(info.out.find(s.id), std::string::npos);
    EXPECT_NE(info.out.find(s.reason), std::string::npos);
  }
  const auto storey = RunCommand(kCli + " bim info --json --storey Erdgeschoss " + path);
  ASSERT_EQ(storey.exit_code, 0) << storey.err;
  EXPECT_LT(bim::ParseJson(storey.out, "stdout").walls.size(), model.walls.size());
}

TEST(Cli, ConvertPlanPerturb) {
  TempDir dir;
  const auto convert = RunCommand(kCli + " bim convert " + kDemo + " " + dir.File("demo.csv"));
  ASSERT_EQ(convert.exit_code, 0) << convert.err;
  EXPECT_EQ(bim::LoadCsv(dir.File("demo.csv")).walls.size(), 7u);
  for (const char* plan : {"plan.png", "plan.svg"}) {
    const auto r = RunCommand(kCli + " bim plan " + kDemo + " --out " + dir.File(plan));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_GT(ReadText(dir.File(plan)).size(), 1000u);
  }
  const auto perturb =
      RunCommand(kCli + " bim perturb " + kDemo + " " + dir.File("p.json") + " --omit 0.3 --deviate moderate --seed 5");
  ASSERT_EQ(perturb.exit_code, 0) << perturb.err;
  const bim::Model p = bim::LoadJson(dir.File("p.json"));
  EXPECT_EQ(p.walls.size(), 5u);  // round(0.3 * 7) = 2 omitted
  EXPECT_EQ(p.perturbation.size(), 7u);
  const auto again =
      RunCommand(kCli + " bim perturb " + kDemo + " " + dir.File("q.json") + " --omit 0.3 --deviate moderate --seed 5");
  EXPECT_EQ(ReadText(dir.File("p.json")), ReadText(dir.File("q.json")));
  const auto custom =
      RunCommand(kCli + " bim perturb " + kDemo + " " + dir.File("c.json") + " --deviate 0.05,2 --seed 1");
  ASSERT_EQ(custom.exit_code, 0) << custom.err;
  for (const auto& w : bim::LoadJson(dir.File("c.json")).perturbation) {
    EXPECT_LE(std::abs(w.offset), 0.05);
    EXPECT_LE(std::abs(w.angle), 2.0 * M_PI / 180.0 + 1e-15);
  }
}

// Bad input: one line naming the file, exit status 2, and the output left as it was.
void ExpectCleanFailure(const std::string& args, const std::string& named, const std::string& words) {
  TempDir dir;
  const std::string out = dir.File("out.json");
  WriteText(out, "previous result\n");
  const auto r = RunCommand(kCli + " " + args + " " + out);
  EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(r.err.rfind("bimslam: error: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(named), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(words), std::string::npos) << r.err;
  EXPECT_EQ(ReadText(out), "previous result\n");
  EXPECT_FALSE(std::filesystem::exists(out + ".partial"));
}

TEST(Cli, BadInputGivesOneClearErrorAndWritesNothing) {
  TempDir dir;
  ExpectCleanFailure("bim convert /nonexistent/model.ifc", "/nonexistent/model.ifc", "no such file");
  WriteText(dir.File("notifc.ifc"), "hello\n");
  ExpectCleanFailure("bim convert " + dir.File("notifc.ifc"), dir.File("notifc.ifc"), "not an IFC file");
  WriteText(dir.File("bad.csv"), "TAG,X-min,Y-min,Z-min,X-nor,Y-nor,Length,thickness\nw1,1,x,0,0,1,8,0.2\n");
  ExpectCleanFailure("bim convert " + dir.File("bad.csv"), dir.File("bad.csv") + ":2", "'x' is not a finite number");
  WriteText(dir.File("bad.json"), R"({"format": "bimslam-bim", "version": 1, "walls": [], "x": 1})");
  ExpectCleanFailure("bim convert " + dir.File("bad.json"), dir.File("bad.json"), "key 'x'");
  ExpectCleanFailure("bim perturb " + kDemo + " --seed 1 --deviate wild", "--deviate", "is not moderate");
  ExpectCleanFailure("bim convert --storey Attic " + kDemo, "--storey", "no storey 'Attic'");
}

TEST(Cli, TruncatedIfcIsRejected) {
  const std::string source = SharedData("ifc/IfcOpenHouse_IFC4.ifc");
  BIMSLAM_REQUIRE_SHARED(source);
  TempDir dir;
  const std::string text = ReadText(source);
  WriteText(dir.File("cut.ifc"), text.substr(0, text.size() * 2 / 3));
  ExpectCleanFailure("bim convert " + dir.File("cut.ifc"), dir.File("cut.ifc"), "truncated");
}

}  // namespace
}  // namespace bimslam

namespace bimslam {
namespace {

TEST(CliScene, BuildIsDeterministicAndInfoSummarises) {
  TempDir dir;
  const std::string build = kCli + " scene build --preset cs1 --seed 4 --out ";
  const auto a = RunCommand(build + dir.File("a.glb") + " --plan " + dir.File("plan.svg"));
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(RunCommand(build + dir.File("b.glb")).exit_code, 0);
  EXPECT_EQ(ReadText(dir.File("a.glb")), ReadText(dir.File("b.glb")));
  EXPECT_NE(ReadText(dir.File("plan.svg")).find("<svg"), std::string::npos);
  ASSERT_EQ(RunCommand(kCli + " scene build --preset cs1 --seed 5 --out " + dir.File("c.glb")).exit_code, 0);
  EXPECT_NE(ReadText(dir.File("a.glb")), ReadText(dir.File("c.glb")));
  const auto info = RunCommand(kCli + " scene info --json " + dir.File("a.glb"));
  ASSERT_EQ(info.exit_code, 0) << info.err;
  for (const char* key :
       {"\"triangles\"", "\"walls_planned\": 16", "\"walls_built\": 16", "\"walls_missing\": 0", "\"walls_partial\"",
        "\"deviations\"", "\"spaces\": 5", "\"area_m2\"", "\"materials\"", "\"details\"", "\"kind\": \"chalk-line\"",
        "\"class\": \"mark\"", "\"kind\": \"tie-holes\""}) {
    EXPECT_NE(info.out.find(key), std::string::npos) << key << "\n" << info.out;
  }
  const auto table = RunCommand(kCli + " scene info " + dir.File("a.glb"));
  EXPECT_EQ(table.exit_code, 0);
  EXPECT_NE(table.out.find("W16"), std::string::npos);
  EXPECT_NE(table.out.find("spray-mark"), std::string::npos) << table.out;
  EXPECT_EQ(table.out.find("socket"), std::string::npos) << "a shell site has no sockets yet\n" << table.out;
}

TEST(CliScene, BuildsFromABimAndFromAreaAndStage) {
  TempDir dir;
  const auto bim = RunCommand(kCli + " scene build --bim " + kDemo + " --stage cs-mid --out " + dir.File("d.glb"));
  ASSERT_EQ(bim.exit_code, 0) << bim.err;
  const auto bim_info = RunCommand(kCli + " scene info --json " + dir.File("d.glb"));
  ASSERT_EQ(bim_info.exit_code, 0) << bim_info.err;
  EXPECT_NE(bim_info.out.find("\"walls_planned\": 7"), std::string::npos) << bim_info.out;
  const auto area = RunCommand(kCli + " scene build --area 60 --spaces 3 --stage cs-early --out " + dir.File("e.glb"));
  ASSERT_EQ(area.exit_code, 0) << area.err;
  EXPECT_NE(RunCommand(kCli + " scene info " + dir.File("e.glb")).out.find("cs-early"), std::string::npos);
}

TEST(CliScene, BadRequestsGiveOneClearError) {
  TempDir dir;
  WriteText(dir.File("empty.json"), R"({"format": "bimslam-bim", "version": 1, "walls": []})");
  struct Case {
    std::string args, words;
  } cases[] = {
      {"--preset office9", "unknown preset 'office9'"},  {"--preset cs1 --stage painted", "unknown stage 'painted'"},
      {"--bim " + dir.File("empty.json"), "no walls"},   {"--area 20 --spaces 40 --walls 150", "impossible layout"},
      {"--preset cs1 --bim " + kDemo, "exactly one of"},
  };
  for (const Case& c : cases) {
    const std::string out = dir.File("s.glb");
    WriteText(out, "old");
    const auto r = RunCommand(kCli + " scene build " + c.args + " --out " + out);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(c.words), std::string::npos) << r.err;
    EXPECT_EQ(ReadText(out), "old");
  }
  const auto corrupt = RunCommand(kCli + " scene info " + dir.File("empty.json"));
  EXPECT_EQ(corrupt.exit_code, 2);
  EXPECT_NE(corrupt.err.find("empty.json"), std::string::npos);
}

}  // namespace
}  // namespace bimslam

namespace bimslam {
namespace {

// sim render and sim export read the scenario `run` reads, --set included; an export at
// 424x240 replays as written (its own calibration, its IMU).
TEST(CliSim, RenderAndExportTheBenchmarksScenario) {
  TempDir dir;
  WriteText(dir.File("s.yaml"), "building: {preset: cs1}\nsensor: {base: d435i-640}\ntrajectory: {duration_s: 3}\n");
  const auto render =
      RunCommand(kCli + " sim render " + dir.File("s.yaml") + " --at 1.5 --out " + dir.File("sheet.png"));
  ASSERT_EQ(render.exit_code, 0) << render.err;
  EXPECT_EQ(ReadText(dir.File("sheet.png")).substr(1, 3), "PNG");
  EXPECT_NE(render.out.find("frame 45, at 1.500 s"), std::string::npos) << render.out;
  const auto exp = RunCommand(kCli + " sim export " + dir.File("s.yaml") + " --out " + dir.File("ds") +
                              " --frames 2 --set sensor.base=d435i-424 --set sensor.depth.rate_hz=15");
  ASSERT_EQ(exp.exit_code, 0) << exp.err;
  EXPECT_NE(exp.out.find("2 frames"), std::string::npos) << exp.out;
  EXPECT_NE(ReadText(dir.File("ds/calibration.yaml")).find("colour: {width: 424, height: 240"), std::string::npos);
  const auto replay = RunCommand(kCli + " replay " + dir.File("ds") + " --format bimslam --mode orb");
  ASSERT_EQ(replay.exit_code, 0) << replay.err;
  EXPECT_NE(replay.out.find("2 frames"), std::string::npos) << replay.out;
  const auto preset = RunCommand(kCli + " replay " + dir.File("ds") + " --format bimslam --camera d435i");
  EXPECT_EQ(preset.exit_code, 2);
  EXPECT_NE(preset.err.find("key '--camera'"), std::string::npos) << preset.err;
  // A paper scenario exports as it runs.
  const auto paper = RunCommand(kCli + " sim export " + SourcePath("scenarios/paper/cs1.yaml") + " --out " +
                                dir.File("cs1") + " --frames 1 --set sensor.base=d435i-424 --run 2");
  ASSERT_EQ(paper.exit_code, 0) << paper.err;
  EXPECT_TRUE(std::filesystem::exists(dir.File("cs1/bim.json")));
  // Bad input: one line, exit 2.
  WriteText(dir.File("bad.yaml"), "building: {preset: cs1}\nsensr: d435i\n");
  const auto bad = RunCommand(kCli + " sim render " + dir.File("bad.yaml") + " --at 1 --out " + dir.File("x.png"));
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("bad.yaml:2: key 'sensr'"), std::string::npos) << bad.err;
  const auto late = RunCommand(kCli + " sim render " + dir.File("s.yaml") + " --at 99 --out " + dir.File("x.png"));
  EXPECT_EQ(late.exit_code, 2);
  EXPECT_FALSE(std::filesystem::exists(dir.File("x.png")));
  const auto again = RunCommand(kCli + " sim export " + dir.File("s.yaml") + " --out " + dir.File("ds"));
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_NE(again.err.find("not empty"), std::string::npos) << again.err;
}

}  // namespace
}  // namespace bimslam

namespace bimslam {
namespace {

// `--first-run K` runs run K of a series alone: its noise seed is the scenario's seed + K, as
// the K-th of `--runs`; ci/suite's seeds rely on it.
TEST(CliRun, FirstRunPicksTheNoiseSeedOfThatRun) {
  TempDir dir;
  const auto run = RunCommand(kCli + " run " + SourcePath("scenarios/default.yaml") +
                              " --mode opencv-odometry --first-run 2 --runs 1 --set trajectory.duration_s=1"
                              " --set trajectory.path_length_m=0 --out " +
                              dir.File("out"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("default opencv-odometry run 2:"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("full ATE"), std::string::npos) << run.out;
  EXPECT_FALSE(std::filesystem::exists(dir.File("out/default/opencv-odometry/run0")));
  const std::string metrics = ReadText(dir.File("out/default/opencv-odometry/run2/metrics.json"));
  EXPECT_NE(metrics.find("\"seed\": 3,"), std::string::npos) << metrics;  // default.yaml's seed is 1
  EXPECT_NE(RunCommand(kCli + " run " + SourcePath("scenarios/default.yaml") + " --first-run -1").exit_code, 0);
}

TEST(CliEval, PrintsAteAndRpe) {
  const std::string gt = SharedData("trajectories/freiburg1_xyz-groundtruth.txt");
  const std::string est = SharedData("trajectories/freiburg1_xyz-rgbdslam.txt");
  BIMSLAM_REQUIRE_SHARED(gt);
  BIMSLAM_REQUIRE_SHARED(est);
  const auto table = RunCommand(kCli + " eval " + gt + " " + est);
  ASSERT_EQ(table.exit_code, 0) << table.err;
  EXPECT_NE(table.out.find("rmse"), std::string::npos);
  const auto json = RunCommand(kCli + " eval --json " + gt + " " + est);
  ASSERT_EQ(json.exit_code, 0);
  EXPECT_NE(json.out.find("\"ate_m\""), std::string::npos);
  EXPECT_NE(json.out.find("\"rpe_m_per_m\""), std::string::npos);
  const auto bad = RunCommand(kCli + " eval " + gt + " " + est + " --align sim3");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--align"), std::string::npos);
  const auto missing = RunCommand(kCli + " eval " + gt + " /nonexistent.txt");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("/nonexistent.txt: no such file"), std::string::npos) << missing.err;
}

}  // namespace
}  // namespace bimslam

namespace bimslam {
namespace {

TEST(CliReplay, WritesTrajectoriesAndMetrics) {
  const std::string folder = SharedData("rgbd/tum_fr2_desk_50");
  BIMSLAM_REQUIRE_SHARED(folder);
  TempDir dir;
  const auto r = RunCommand(kCli + " replay " + folder + " --camera tum-fr2 --mode opencv-odometry --frames 10 --out " +
                            dir.File("run"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string metrics = ReadText(dir.File("run/metrics.json"));
  for (const char* key : {"\"ate_rmse_m\"", "\"tracked_fraction\"", "\"frames\": 10", "\"mode\": \"opencv-odometry\"",
                          "\"map_rmse_m\": null", "\"wall_matching\"", "\"opt_ms_mean\": null"}) {
    EXPECT_NE(metrics.find(key), std::string::npos) << key << "\n" << metrics;
  }
  EXPECT_EQ(ReadTumTrajectory(dir.File("run/trajectory.tum")).size(), 10u);
  EXPECT_EQ(ReadText(dir.File("run/overview.png")).substr(1, 3), "PNG");
  const auto bad = RunCommand(kCli + " replay " + folder + " --mode orb-slam9");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("unknown mode 'orb-slam9'"), std::string::npos) << bad.err;
  const auto missing = RunCommand(kCli + " replay /nonexistent --format icl");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("/nonexistent"), std::string::npos) << missing.err;
}

}  // namespace
}  // namespace bimslam
