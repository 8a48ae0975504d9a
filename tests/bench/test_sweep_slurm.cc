// The Slurm executor on a real one-node cluster (ci/slurm-fixture, started as root by the ctest
// fixture `slurm`; SLURM_CONF points at it): a 2 x 2 sweep through a job array reports byte for
// byte what the local executor reports, a killed cell is the one cell a re-run submits, and a
// malformed spec submits nothing.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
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
const std::string kTiny = SourcePath("tests/bench/sweeps/tiny.yaml");

// Empty when the cluster answers; otherwise why not, as the failure message.
std::string ClusterProblem() {
  const char* conf = std::getenv("SLURM_CONF");
  if (!conf) {
    return "SLURM_CONF is not set: these tests need the one-node cluster of ci/slurm-fixture "
           "(ctest starts it as root through the fixture `slurm`; by hand: sudo ci/slurm-fixture start DIR, "
           "then SLURM_CONF=DIR/slurm.conf)";
  }
  const auto sinfo = RunCommand("sinfo -h -o %T");
  if (sinfo.exit_code != 0 || sinfo.out.empty()) {
    return std::string("the Slurm cluster of ") + conf + " does not answer (sinfo: " + sinfo.err +
           "); was ci/slurm-fixture started as root?";
  }
  return "";
}

#define REQUIRE_CLUSTER()                         \
  do {                                            \
    const std::string problem = ClusterProblem(); \
    ASSERT_TRUE(problem.empty()) << problem;      \
  } while (false)

std::map<std::string, std::string> FilesUnder(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).string()] = ReadText(e.path().string());
  }
  return files;
}

std::string Sweep(const std::string& spec, const fs::path& out, const std::string& options) {
  return kCli + " sweep " + spec + " --out " + out.string() + " " + options;
}

TEST(SlurmSweep, ReportIsByteIdenticalToTheLocalExecutors) {
  REQUIRE_CLUSTER();
  TempDir dir;
  const auto local = RunCommand(Sweep(kTiny, dir.path() / "local", "--jobs 2"));
  ASSERT_EQ(local.exit_code, 0) << local.out << local.err;
  const auto slurm = RunCommand(Sweep(kTiny, dir.path() / "slurm", "--executor slurm --wait --poll 0.3"));
  ASSERT_EQ(slurm.exit_code, 0) << slurm.out << slurm.err;
  EXPECT_NE(slurm.out.find("submitted Slurm job"), std::string::npos) << slurm.out;
  EXPECT_NE(slurm.out.find("(--array=0-3)"), std::string::npos) << slurm.out;
  EXPECT_NE(slurm.out.find("4 cells ran, 0 failed"), std::string::npos) << slurm.out;
  // Each array task ran sweep-cell and logged beside the sweep.
  size_t task_logs = 0;
  for (const auto& e : fs::directory_iterator(dir.path() / "slurm" / "logs")) {
    task_logs += e.path().filename().string().rfind("slurm-", 0) == 0 ? 1 : 0;
  }
  EXPECT_EQ(task_logs, 4u);
  for (const char* folder : {"local", "slurm"}) {
    const auto report = RunCommand(kCli + " report " + (dir.path() / folder).string());
    ASSERT_EQ(report.exit_code, 0) << report.err;
  }
  const auto a = FilesUnder(dir.path() / "local" / "report"), b = FilesUnder(dir.path() / "slurm" / "report");
  ASSERT_FALSE(a.empty());
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, bytes] : a) {
    ASSERT_TRUE(b.count(name)) << name;
    EXPECT_EQ(bytes, b.at(name)) << name << " differs between the local and the Slurm sweep";
  }
  EXPECT_NE(a.at("report.md").find("4 runs in 2 cells"), std::string::npos) << a.at("report.md");
}

TEST(SlurmSweep, AKilledCellIsTheOneCellARerunRuns) {
  REQUIRE_CLUSTER();
  TempDir dir;
  const fs::path out = dir.path() / "sweep";
  const std::string log = dir.File("first.out"), status = dir.File("first.status");
  ASSERT_EQ(std::system(("(" + Sweep(kTiny, out, "--executor slurm --wait --poll 0.3") + " >" + log +
                         " 2>&1; echo $? >" + status + ") </dev/null &")
                            .c_str()),
            0);
  // A cell at work: its partial folder names the process; kill it as a pre-emption would.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  std::string killed;
  while (killed.empty() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (!fs::is_directory(out / "cells" / ".partial")) continue;
    for (const auto& e : fs::directory_iterator(out / "cells" / ".partial")) {
      const fs::path running = e.path() / "running.json";
      if (!fs::exists(running)) continue;
      std::this_thread::sleep_for(std::chrono::milliseconds(800));  // well into the run
      const std::string text = ReadText(running.string());
      const size_t at = text.find("\"pid\":");
      ASSERT_NE(at, std::string::npos) << text;
      const int pid = std::atoi(text.c_str() + at + 6);
      ASSERT_GT(pid, 1);
      ASSERT_EQ(::kill(pid, SIGKILL), 0) << "pid " << pid;
      killed = e.path().filename().string();
      break;
    }
  }
  ASSERT_FALSE(killed.empty()) << "no cell was seen running";
  while (!fs::exists(status) && std::chrono::steady_clock::now() < deadline + std::chrono::seconds(60)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  ASSERT_TRUE(fs::exists(status)) << ReadText(log);
  const std::string first = ReadText(log);
  EXPECT_EQ(std::atoi(ReadText(status).c_str()), 1) << first;
  EXPECT_NE(first.find("failed: task "), std::string::npos) << first;
  EXPECT_NE(first.find(" cell " + killed), std::string::npos) << first;
  EXPECT_NE(first.find("3 cells ran, 1 failed"), std::string::npos) << first;
  EXPECT_NE(first.find("logs/slurm-"), std::string::npos) << first;
  // No half-written result: the killed cell has no folder of results.
  EXPECT_FALSE(fs::exists(out / "cells" / killed));
  std::map<std::string, fs::file_time_type> finished;
  for (const auto& e : fs::directory_iterator(out / "cells")) {
    if (e.path().filename() == ".partial") continue;
    finished[e.path().filename().string()] = fs::last_write_time(e.path() / "cell.json");
  }
  EXPECT_EQ(finished.size(), 3u);

  const auto again = RunCommand(Sweep(kTiny, out, "--executor slurm --wait --poll 0.3"));
  ASSERT_EQ(again.exit_code, 0) << again.out << again.err;
  EXPECT_NE(again.out.find("4 cells, 3 finished, 1 to run"), std::string::npos) << again.out;
  EXPECT_NE(again.out.find("1 array tasks (--array="), std::string::npos) << again.out;
  EXPECT_TRUE(fs::exists(out / "cells" / killed / "metrics.json"));
  for (const auto& [id, time] : finished) {
    EXPECT_EQ(fs::last_write_time(out / "cells" / id / "cell.json"), time) << id << " ran again";
  }
  EXPECT_FALSE(fs::exists(out / "cells" / ".partial" / killed));
  const auto third = RunCommand(Sweep(kTiny, out, "--executor slurm --wait"));
  EXPECT_EQ(third.exit_code, 0);
  EXPECT_NE(third.out.find("nothing to run"), std::string::npos) << third.out;
}

TEST(SlurmSweep, AMalformedSpecSubmitsNothing) {
  REQUIRE_CLUSTER();
  const auto jobs_before = RunCommand("squeue -h -o %i");
  TempDir dir;
  const std::string scenario = SourcePath("scenarios/default.yaml");
  struct Case {
    std::string text, where;
  };
  const std::vector<Case> cases = {
      {"scenarios: [" + scenario + "]\nmodes: [bim]\ngrids: {slam.bim.alpha: [0.5]}\n", ":3: key 'grids': unknown key"},
      {"scenarios: [" + scenario + "]\nmodes: [bim]\ngrid: {}\n", ":3: key 'grid': is empty"},
      {"scenarios: [" + scenario + "]\nmodes: [bim]\ngrid:\n  slam.bim.tau_p:\n    - 0.4\n    - wide\n",
       ":6: key 'slam.bim.tau_p': slam.bim.tau_p: wide: must be a number"},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    const std::string spec = dir.File("spec" + std::to_string(i) + ".yaml");
    WriteText(spec, cases[i].text);
    const fs::path out = dir.path() / ("out" + std::to_string(i));
    const auto r = RunCommand(Sweep(spec, out, "--executor slurm --wait"));
    EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
    EXPECT_NE(r.err.find("bimslam: error: " + spec + cases[i].where), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
    EXPECT_FALSE(fs::exists(out)) << "nothing written for a malformed spec";
    EXPECT_EQ(r.out.find("submitted"), std::string::npos) << r.out;
  }
  EXPECT_EQ(RunCommand("squeue -h -o %i").out, jobs_before.out);
}

}  // namespace
}  // namespace bimslam
