// `bimslam sweep` with the local executor end to end: a sweep of one tiny cell runs as a child
// `bimslam sweep-cell`, a second run finds it finished, and `bimslam report` tabulates it.
#include <gtest/gtest.h>

#include <filesystem>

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

}  // namespace
}  // namespace bimslam
