// External peers end to end (label e2e): a short scenario exported, the rgbd_tum stand-in run on
// it as ORB-SLAM3 would be, its trajectory scored like a built-in mode's; and each way the
// program can fail, or be missing, as one clear error from `bimslam run`.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <filesystem>

#include "bimslam/bench/runner.h"
#include "bimslam/bench/summary.h"
#include "bimslam/core/trajectory_io.h"
#include "support/test_support.h"

namespace bimslam::bench {
namespace {

using bimslam::testing::ReadText;
using bimslam::testing::RunCommand;
using bimslam::testing::SourcePath;
using bimslam::testing::TempDir;
using bimslam::testing::WriteText;
namespace fs = std::filesystem;

const std::string kCli = BIMSLAM_CLI;
// Three seconds of the default walk: 46 frames at 15 Hz.
const std::vector<std::string> kShort = {"trajectory.duration_s=3", "trajectory.path_length_m=0.3"};
constexpr size_t kFrames = 46;

// A peers folder with the stand-in as `NAME`, told to behave so, and its vocabulary.
std::string WritePeer(const TempDir& dir, const std::string& name, const std::string& behaviour,
                      const std::string& extra = "timeout_s: 30\n",
                      const std::string& settings = "{export: orbslam3_rgbd.yaml}") {
  fs::create_directories(dir.path() / "peers");
  WriteText(dir.File("peers/vocabulary.txt"), "a vocabulary\n");
  const std::string path = dir.File("peers/" + name + ".yaml");
  WriteText(path, "executable: " BIMSLAM_STANDIN
                  "\n"
                  "files: {vocabulary: vocabulary.txt}\n"
                  "settings: " +
                      settings +
                      "\n"
                      "command: ['{exe}', '{vocabulary}', '{settings}', '{dataset}', '{associations}']\n"
                      "environment: {STANDIN_BEHAVIOUR: " +
                      behaviour +
                      ", STANDIN_SKIP_FIRST: '3'}\n"
                      "trajectory: {file: CameraTrajectory.txt, format: tum}\n" +
                      extra);
  return path;
}

TEST(ExternalPeerE2e, TheStandInIsExportedRunAndScoredLikeABuiltInMode) {
  TempDir dir;
  const std::string peer = WritePeer(dir, "standin", "track");
  const Scenario s = LoadScenario(SourcePath("scenarios/default.yaml"), kShort);
  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(2);
  const std::string run = dir.File("run");
  const RunResult r = RunScenario(s, "external:" + peer, 0, device, pool, run);
  EXPECT_EQ(r.mode, "external:standin");
  EXPECT_EQ(r.frames, kFrames);
  // The first three frames it reports nothing for count as not tracked.
  EXPECT_NEAR(r.tracked_fraction, (kFrames - 3.0) / kFrames, 1e-12);
  // Its poses are the truth moved by a 2 mm wobble: the full ATE sees the wobble, no more (a
  // wrong pose convention, stamp matching or anchoring would give decimetres).
  ASSERT_TRUE(r.ate_rmse_m);
  EXPECT_GT(*r.ate_rmse_m, 0.0005);
  EXPECT_LT(*r.ate_rmse_m, 0.004);
  EXPECT_GT(r.fps, 0.0);
  EXPECT_FALSE(r.map_error_bim);  // what only the SLAM modes have is not there
  EXPECT_FALSE(r.wall_matching);
  ASSERT_TRUE(r.sequence);

  const nlohmann::json metrics = nlohmann::json::parse(ReadText(run + "/metrics.json"));
  EXPECT_EQ(metrics["mode"], "external:standin");
  EXPECT_EQ(metrics["frames"], kFrames);
  EXPECT_DOUBLE_EQ(metrics["ate_rmse_m"].get<double>(), *r.ate_rmse_m);
  EXPECT_TRUE(metrics["map_rmse_m"].is_null());
  const StampedTrajectory estimate = ReadTumTrajectory(run + "/trajectory.tum");
  const StampedTrajectory truth = ReadTumTrajectory(run + "/groundtruth.tum");
  ASSERT_EQ(estimate.size(), kFrames - 3);
  ASSERT_EQ(truth.size(), kFrames);
  // At the frames' exact times, placed where the truth is at the first pose it gave.
  EXPECT_EQ(estimate.front().t_ns, truth[3].t_ns);
  EXPECT_TRUE(estimate.front().T_w_c.IsApprox(truth[3].T_w_c, 1e-6, 1e-6));
  EXPECT_LT((estimate.back().T_w_c.translation() - truth.back().T_w_c.translation()).norm(), 0.005);
  // The program's output and files stay in the run folder; the export's frames do not.
  EXPECT_NE(ReadText(run + "/peer.log").find("Images in the sequence: 46"), std::string::npos);
  EXPECT_TRUE(fs::is_regular_file(run + "/work/CameraTrajectory.txt"));
  EXPECT_FALSE(fs::exists(run + "/dataset"));
  EXPECT_FALSE(fs::exists(run + "/dataset.partial"));
  // In the same tables as the built-in modes.
  WriteSummary({r}, dir.File("summary"));
  const std::string summary = ReadText(dir.File("summary/summary.md"));
  EXPECT_NE(summary.find("| external:standin |"), std::string::npos) << summary;
  EXPECT_NE(ReadText(dir.File("summary/summary.csv")).find("default,external:standin,1,46,"), std::string::npos);
}

TEST(ExternalPeerE2e, ASettingsTemplateIsFilledFromTheExportsCalibration) {
  TempDir dir;
  fs::create_directories(dir.path() / "peers");
  // A complete ORB-SLAM3 settings file, as a template: the stand-in accepts it only complete.
  WriteText(dir.File("peers/template.yaml"),
            "%YAML:1.0\nFile.version: \"1.0\"\nCamera.type: \"PinHole\"\n"
            "Camera1.fx: {fx}\nCamera1.fy: {fy}\nCamera1.cx: {cx}\nCamera1.cy: {cy}\n"
            "Camera.width: {width}\nCamera.height: {height}\nCamera.fps: {fps}\nCamera.RGB: 1\n"
            "Stereo.ThDepth: 40.0\nStereo.b: {baseline_m}\nRGBD.DepthMapFactor: {depth_factor}\n"
            "ORBextractor.nFeatures: {features}\nORBextractor.scaleFactor: {orb_scale_factor}\n"
            "ORBextractor.nLevels: {orb_levels}\nORBextractor.iniThFAST: {orb_ini_fast}\n"
            "ORBextractor.minThFAST: {orb_min_fast}\n"
            "Viewer.KeyFrameSize: 0.05\nViewer.KeyFrameLineWidth: 1.0\nViewer.GraphLineWidth: 0.9\n"
            "Viewer.PointSize: 2.0\nViewer.CameraSize: 0.08\nViewer.CameraLineWidth: 3.0\n"
            "Viewer.ViewpointX: 0.0\nViewer.ViewpointY: -0.7\nViewer.ViewpointZ: -1.8\nViewer.ViewpointF: 500.0\n");
  const std::string peer =
      WritePeer(dir, "templated", "track", "timeout_s: 30\n", "{template: template.yaml, fields: {features: 777}}");
  const Scenario s = LoadScenario(SourcePath("scenarios/default.yaml"), kShort);
  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(2);
  const RunResult r = RunScenario(s, "external:" + peer, 0, device, pool, dir.File("run"));
  EXPECT_EQ(r.frames, kFrames);
  const std::string settings = ReadText(dir.File("run/work/settings.yaml"));
  EXPECT_NE(settings.find("ORBextractor.nFeatures: 777\n"), std::string::npos) << settings;
  EXPECT_NE(settings.find("Camera.width: " + std::to_string(s.sensor.colour.width) + "\n"), std::string::npos)
      << settings;
  EXPECT_NE(settings.find("Camera.fps: 15\n"), std::string::npos) << settings;
}

// `bimslam run` with the peers in dir/peers: exit status 2 and, after the progress lines, one
// error line naming `named` with `words`; nothing of the run's results written, an earlier
// summary left as it was.
void ExpectOneClearError(const TempDir& dir, const std::string& mode, const std::string& named,
                         const std::string& words, const std::string& env = "") {
  const std::string out = dir.File("out");
  fs::create_directories(out);
  WriteText(out + "/summary.md", "an earlier summary\n");
  std::string command = env + " BIMSLAM_PEERS=" + dir.File("peers") + " " + kCli + " run " +
                        SourcePath("scenarios/default.yaml") + " --mode " + mode + " --out " + out;
  for (const std::string& o : kShort) command += " --set " + o;
  const auto r = RunCommand(command);
  EXPECT_EQ(r.exit_code, 2) << mode << "\n" << r.err;
  EXPECT_EQ(r.out, "") << mode;
  const size_t first_error = r.err.find("bimslam: error: ");
  ASSERT_NE(first_error, std::string::npos) << r.err;
  const std::string error = r.err.substr(first_error);
  EXPECT_EQ(std::count(error.begin(), error.end(), '\n'), 1) << r.err;  // one line, the last
  EXPECT_NE(error.find(named), std::string::npos) << error;
  EXPECT_NE(error.find(words), std::string::npos) << error;
  EXPECT_EQ(ReadText(out + "/summary.md"), "an earlier summary\n");
  EXPECT_FALSE(fs::exists(out + "/default/" + mode + "/run0/metrics.json")) << mode;
}

TEST(ExternalPeerE2e, FailureHangAndGarbageEachGiveOneClearErrorNamingTheLog) {
  TempDir dir;
  WritePeer(dir, "fails", "fail");
  WritePeer(dir, "crashes", "crash");
  WritePeer(dir, "hangs", "hang", "timeout_s: 1.5\ntimeout_per_frame_s: 0\n");
  WritePeer(dir, "garbage", "garbage");
  WritePeer(dir, "empty", "empty");
  WritePeer(dir, "silent", "silent");
  const auto log = [&](const std::string& name) { return dir.File("out/default/external:" + name + "/run0/peer.log"); };
  ExpectOneClearError(dir, "external:fails", log("fails"), "exited with status 3; its output is in this log");
  EXPECT_NE(ReadText(log("fails")).find("stand-in told to fail"), std::string::npos);
  ExpectOneClearError(dir, "external:crashes", log("crashes"), "was killed by signal 6");
  const auto start = std::chrono::steady_clock::now();
  ExpectOneClearError(dir, "external:hangs", log("hangs"), "did not finish within 1.5 s");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 60.0);
  ExpectOneClearError(dir, "external:garbage", log("garbage"), "wrote a malformed trajectory");
  ExpectOneClearError(dir, "external:empty", log("empty"), "wrote an empty trajectory");
  ExpectOneClearError(dir, "external:silent", log("silent"), "wrote no trajectory");
  // After a failure the export stays for running the program by hand, complete.
  EXPECT_TRUE(fs::is_regular_file(dir.File("out/default/external:fails/run0/dataset/associations.txt")));
}

TEST(ExternalPeerE2e, IncompleteSettingsFailAsOrbSlam3Would) {
  TempDir dir;
  fs::create_directories(dir.path() / "peers");
  WriteText(dir.File("peers/old.yaml"), "%YAML:1.0\nFile.version: \"1.0\"\nCamera.type: \"PinHole\"\n");
  WritePeer(dir, "old-settings", "track", "timeout_s: 30\n", "{template: old.yaml}");
  ExpectOneClearError(dir, "external:old-settings", "external:old-settings/run0/peer.log", "exited with status 255");
  EXPECT_NE(ReadText(dir.File("out/default/external:old-settings/run0/peer.log"))
                .find("Camera1.fx required parameter does not exist"),
            std::string::npos);
}

TEST(ExternalPeerE2e, AMissingProgramFailsBeforeAnythingIsRendered) {
  TempDir dir;
  fs::create_directories(dir.path() / "peers");
  WriteText(dir.File("peers/absent.yaml"),
            "executable: /nonexistent/bin/rgbd_tum\n"
            "command: ['{exe}', '{dataset}']\ntrajectory: {file: t.txt}\n");
  const std::string absent = dir.File("peers/absent.yaml");
  const std::string orbslam3 = SourcePath("scenarios/peers/orbslam3.yaml");
  struct Case {
    std::string mode, env, named, words;
  } cases[] = {
      {"external:absent", "", absent, "the executable /nonexistent/bin/rgbd_tum is not there"},
      {"external:" + absent, "", absent, "is not installed"},
      {"external:nobody", "", "--mode", "no peer file"},
      // The shipped peer, looked up by name in the source tree's scenarios/peers.
      {"external:orbslam3", "env -u BIMSLAM_PEERS -u ORBSLAM3_ROOT", "scenarios/peers/orbslam3.yaml",
       "the environment variable ORBSLAM3_ROOT is not set"},
      {"external:orbslam3", "env -u BIMSLAM_PEERS ORBSLAM3_ROOT=/nonexistent/ORB_SLAM3",
       "scenarios/peers/orbslam3.yaml", "the executable /nonexistent/ORB_SLAM3/Examples/RGB-D/rgbd_tum is not there"},
  };
  for (const Case& c : cases) {
    const std::string env = c.env.empty() ? "env BIMSLAM_PEERS=" + dir.File("peers") : c.env;
    std::string command = env + " " + kCli + " run " + SourcePath("scenarios/default.yaml") + " --mode orb," + c.mode +
                          " --out " + dir.File("out");
    const auto r = RunCommand(command);
    EXPECT_EQ(r.exit_code, 2) << c.mode << "\n" << r.err;
    // One line and nothing else: not even the first mode was run.
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(r.err.rfind("bimslam: error: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(c.named), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.words), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir.File("out"))) << c.mode;
  }
}

}  // namespace
}  // namespace bimslam::bench
