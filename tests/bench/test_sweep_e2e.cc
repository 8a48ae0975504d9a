// `bimslam sweep` with the local executor end to end: a sweep of one tiny cell runs as a child
// `bimslam sweep-cell`, a second run finds it finished, and `bimslam report` tabulates it.
#include <gtest/gtest.h>

#include <signal.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "support/test_support.h"

namespace bimslam {
namespace {

namespace fs = std::filesystem;
using testing::ReadText;
using testing::RunCommand;
using testing::SourcePath;
using testing::TempDir;
using testing::WriteText;

const std::string kCli = BIMSLAM_CLI;

TEST(SweepE2e, LocalSweepRunsResumesAndReports) {
  TempDir dir;
  const std::string spec = dir.File("one.yaml");
  WriteText(spec, "scenarios: [" + SourcePath("scenarios/default.yaml") +
                      "]\nmodes: [bim]\nset: {trajectory.duration_s: 4, trajectory.path_length_m: 0.3}\n");
  const std::string out = dir.File("sweep");
  const auto dry = RunCommand(kCli + " sweep " + spec + " --out " + out + " --dry-run");
  ASSERT_EQ(dry.exit_code, 0) << dry.err;
  EXPECT_NE(dry.out.find("1 cells, 0 finished, 1 to run"), std::string::npos) << dry.out;
  EXPECT_FALSE(fs::exists(fs::path(out) / "cells" / ".partial"));
  const auto first = RunCommand(kCli + " sweep " + spec + " --out " + out + " --jobs 1");
  ASSERT_EQ(first.exit_code, 0) << first.out << first.err;
  EXPECT_NE(first.out.find("1 cells ran, 0 failed"), std::string::npos) << first.out;
  EXPECT_NE(first.err.find("1/1 cells"), std::string::npos) << first.err;  // the progress over cells
  size_t cells = 0;
  for (const auto& e : fs::directory_iterator(fs::path(out) / "cells")) {
    if (e.path().filename() == ".partial") continue;
    ++cells;
    EXPECT_TRUE(fs::exists(e.path() / "metrics.json"));
    EXPECT_NE(ReadText((e.path() / "cell.json").string()).find("\"trajectory.duration_s=4\""), std::string::npos);
  }
  EXPECT_EQ(cells, 1u);
  const auto again = RunCommand(kCli + " sweep " + spec + " --out " + out + " --jobs 1");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.out.find("1 cells, 1 finished, 0 to run"), std::string::npos) << again.out;
  const auto report = RunCommand(kCli + " report " + out);
  ASSERT_EQ(report.exit_code, 0) << report.err;
  const std::string md = ReadText((fs::path(out) / "report" / "report.md").string());
  EXPECT_NE(md.find("1 runs in 1 cells"), std::string::npos) << md;
  EXPECT_NE(md.find("| default | bim |"), std::string::npos) << md;
}

// Ctrl-C (SIGINT to the sweep) stops the running cell with it; its partial folder is no result,
// and the same command then runs both cells.
TEST(SweepE2e, AnInterruptedLocalSweepStopsItsCellsAndResumes) {
  TempDir dir;
  const std::string spec = dir.File("two.yaml");
  WriteText(spec, "scenarios: [" + SourcePath("scenarios/default.yaml") +
                      "]\nmodes: [bim]\nseeds: [1, 2]\n"
                      "set: {trajectory.duration_s: 4, trajectory.path_length_m: 0.3, sensor.depth.rate_hz: 6}\n");
  const fs::path out = dir.path() / "sweep";
  const std::string log = dir.File("first.out"), status = dir.File("first.status"), pid = dir.File("first.pid");
  // The sweep in the background, its pid and, at its end, its exit status in files.
  ASSERT_EQ(std::system(("(sh -c 'echo $$ >" + pid + "; exec " + kCli + " sweep " + spec + " --out " + out.string() +
                         " --jobs 1' >" + log + " 2>&1 </dev/null; echo $? >" + status + ") &")
                            .c_str()),
            0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  const fs::path partial = out / "cells" / ".partial";
  bool running = false;
  while (!running && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (!fs::is_directory(partial)) continue;
    for (const auto& e : fs::directory_iterator(partial)) running = running || fs::exists(e.path() / "running.json");
  }
  ASSERT_TRUE(running) << ReadText(log);
  const int sweep = std::atoi(ReadText(pid).c_str());
  ASSERT_GT(sweep, 1);
  ASSERT_EQ(::kill(sweep, SIGINT), 0);
  while (!fs::exists(status) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(fs::exists(status));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the status written whole
  EXPECT_EQ(std::atoi(ReadText(status).c_str()), 130) << ReadText(log);
  EXPECT_NE(ReadText(log).find("interrupted"), std::string::npos) << ReadText(log);
  // The cell's process is gone: no live process is named in a partial folder.
  for (const auto& e : fs::directory_iterator(partial)) {
    const std::string text = ReadText((e.path() / "running.json").string());
    const size_t at = text.find("\"pid\":");
    if (at == std::string::npos) continue;
    const int cell = std::atoi(text.c_str() + at + 6);
    EXPECT_NE(::kill(cell, 0), 0) << "cell process " << cell << " still runs";
  }
  const auto again = RunCommand(kCli + " sweep " + spec + " --out " + out.string() + " --jobs 1");
  ASSERT_EQ(again.exit_code, 0) << again.out << again.err;
  EXPECT_NE(again.out.find("2 cells, 0 finished, 2 to run"), std::string::npos) << again.out;
  EXPECT_NE(again.out.find("2 cells ran, 0 failed"), std::string::npos) << again.out;
}

}  // namespace
}  // namespace bimslam
