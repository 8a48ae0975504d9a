// External peers without a scenario: peer files (strict parsing, the shipped ORB-SLAM3 one),
// finding what they name, settings templates, running a program (exit, log, timeout), and
// matching a trajectory to exported frames.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>

#include "bimslam/bench/external_peer.h"
#include "bimslam/bench/process.h"
#include "bimslam/core/input_error.h"
#include "support/test_support.h"

namespace bimslam::bench {
namespace {

using bimslam::testing::ExpectInputError;
using bimslam::testing::ReadText;
using bimslam::testing::SourcePath;
using bimslam::testing::TempDir;
using bimslam::testing::WriteText;

const char kMinimal[] =
    "executable: /bin/true\n"
    "command: ['{exe}', '{dataset}']\n"
    "trajectory: {file: out.txt}\n";

// An environment variable set for one test and restored after it.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value) {
      ::setenv(name, value, 1);
    } else {
      ::unsetenv(name);
    }
  }
  ~ScopedEnv() {
    if (old_) {
      ::setenv(name_.c_str(), old_->c_str(), 1);
    } else {
      ::unsetenv(name_.c_str());
    }
  }

 private:
  std::string name_;
  std::optional<std::string> old_;
};

TEST(PeerFile, TheShippedOrbSlam3FileReadsAsItsInterfaceSays) {
  const std::string path = FindPeerFile("orbslam3");
  EXPECT_EQ(std::filesystem::path(path), std::filesystem::path(SourcePath("scenarios/peers/orbslam3.yaml")));
  const PeerFile p = LoadPeerFile(path);
  EXPECT_EQ(p.name, "orbslam3");
  EXPECT_EQ(p.root_env, "ORBSLAM3_ROOT");
  EXPECT_EQ(p.executable, "Examples/RGB-D/rgbd_tum");
  ASSERT_EQ(p.files.size(), 1u);
  EXPECT_EQ(p.files[0].first, "vocabulary");
  EXPECT_EQ(p.settings_export, "orbslam3_rgbd.yaml");
  // rgbd_tum VOCABULARY SETTINGS SEQUENCE ASSOCIATIONS, writing CameraTrajectory.txt where it runs.
  EXPECT_EQ(p.command,
            (std::vector<std::string>{"{exe}", "{vocabulary}", "{settings}", "{dataset}", "{associations}"}));
  EXPECT_EQ(p.trajectory_file, "CameraTrajectory.txt");
  EXPECT_EQ(p.trajectory_format, "tum");
  EXPECT_GT(p.timeout_s, 0.0);
  EXPECT_GT(p.timeout_per_frame_s, 0.0);
}

TEST(PeerFile, EveryFieldIsRead) {
  const PeerFile p = ParsePeerFile(
      "description: a peer\nroot_env: PEER_ROOT\nroot: ../opt\nexecutable: bin/slam\n"
      "files: {vocabulary: voc.txt, model: m.bin}\n"
      "settings: {template: t.yaml, fields: {features: 900}}\n"
      "command: ['{exe}', '--voc={vocabulary}', '{settings}', '{dataset}', '{associations}', '{trajectory_out}',"
      " '{work}', '{frames}', '{model}']\n"
      "environment: {MODE: fast, OUT: '{work}/x'}\n"
      "trajectory: {file: poses.txt, format: tum}\ntimeout_s: 12.5\ntimeout_per_frame_s: 0.25\n",
      "dir/mine.yaml");
  EXPECT_EQ(p.source, "dir/mine.yaml");
  EXPECT_EQ(p.name, "mine");
  EXPECT_EQ(p.description, "a peer");
  EXPECT_EQ(p.root_env, "PEER_ROOT");
  EXPECT_EQ(p.root, "../opt");
  EXPECT_EQ(p.executable, "bin/slam");
  EXPECT_EQ(p.files, (std::vector<std::pair<std::string, std::string>>{{"vocabulary", "voc.txt"}, {"model", "m.bin"}}));
  EXPECT_EQ(p.settings_template, "t.yaml");
  EXPECT_EQ(p.settings_export, "");
  EXPECT_EQ(p.settings_fields, (std::vector<std::pair<std::string, std::string>>{{"features", "900"}}));
  EXPECT_EQ(p.command.size(), 9u);
  EXPECT_EQ(p.command[1], "--voc={vocabulary}");
  EXPECT_EQ(p.environment, (std::vector<std::pair<std::string, std::string>>{{"MODE", "fast"}, {"OUT", "{work}/x"}}));
  EXPECT_EQ(p.trajectory_file, "poses.txt");
  EXPECT_EQ(p.timeout_s, 12.5);
  EXPECT_EQ(p.timeout_per_frame_s, 0.25);
}

void ExpectPeerFileError(const std::string& text, int line, const std::string& key, const std::string& words) {
  ExpectInputError([&] { ParsePeerFile(text, "p.yaml"); }, "p.yaml", line, key, words, text);
}

TEST(PeerFile, StrictParsing) {
  ExpectPeerFileError(std::string(kMinimal) + "colour: red\n", 4, "colour", "unknown key");
  ExpectPeerFileError("command: [a]\ntrajectory: {file: t}\n", 0, "executable", "is required");
  ExpectPeerFileError("executable: x\ntrajectory: {file: t}\n", 0, "command", "is required");
  ExpectPeerFileError("executable: x\ncommand: ['{exe}']\n", 0, "trajectory", "is required");
  ExpectPeerFileError("executable: x\ncommand: []\ntrajectory: {file: t}\n", 2, "command", "must be a list");
  ExpectPeerFileError("executable: x\ncommand: ['{exe}', '{vocabulary}']\ntrajectory: {file: t}\n", 0, "command",
                      "unknown placeholder {vocabulary}");
  ExpectPeerFileError("executable: x\ncommand: ['{exe}', '{settings}']\ntrajectory: {file: t}\n", 0, "command",
                      "unknown placeholder {settings}");
  ExpectPeerFileError(std::string(kMinimal) + "settings: {export: a.yaml, template: b.yaml}\n", 4, "settings",
                      "exactly one of");
  ExpectPeerFileError(std::string(kMinimal) + "settings: {export: a.yaml, fields: {x: 1}}\n", 4, "settings.fields",
                      "template only");
  ExpectPeerFileError(std::string(kMinimal) + "settings: {expor: a.yaml}\n", 4, "settings.expor", "unknown key");
  ExpectPeerFileError("executable: x\ncommand: ['{exe}']\ntrajectory: {file: t, format: kitti}\n", 3,
                      "trajectory.format", "unknown format");
  ExpectPeerFileError("executable: x\ncommand: ['{exe}']\ntrajectory: {file: /abs/t}\n", 3, "trajectory.file",
                      "relative");
  ExpectPeerFileError(std::string(kMinimal) + "timeout_s: -1\n", 4, "timeout_s", "positive");
  ExpectPeerFileError(std::string(kMinimal) + "timeout_s: soon\n", 4, "timeout_s", "a number");
  ExpectPeerFileError(std::string(kMinimal) + "files: {exe: x}\n", 4, "files.exe", "placeholder of its own");
  ExpectPeerFileError(std::string(kMinimal) + "files: {my-file: x}\n", 4, "files.my-file", "letters, digits");
  ExpectPeerFileError(std::string(kMinimal) + "environment: {X: '{nope}'}\n", 0, "environment.X",
                      "unknown placeholder {nope}");
}

TEST(PeerFile, UnknownKeyInTheTrajectorySectionNamesIt) {
  ExpectPeerFileError("executable: x\ncommand: ['{exe}']\ntrajectory: {file: t, frame: world}\n", 3, "trajectory.frame",
                      "unknown key");
}

TEST(PeerFile, FoundByNameInThePeersFolderOrByPath) {
  TempDir dir;
  WriteText(dir.File("mine.yaml"), kMinimal);
  const ScopedEnv peers("BIMSLAM_PEERS", dir.path().c_str());
  EXPECT_EQ(PeersFolder(), dir.path().string());
  EXPECT_EQ(FindPeerFile("mine"), dir.File("mine.yaml"));
  EXPECT_EQ(FindPeerFile(dir.File("mine.yaml")), dir.File("mine.yaml"));
  ExpectInputError([&] { FindPeerFile("theirs"); }, "--mode", 0, "", "peers in " + dir.path().string() + ": mine",
                   "unknown peer");
  EXPECT_EQ(ExternalPeerOf("external:orbslam3"), "orbslam3");
  EXPECT_EQ(ExternalPeerOf("orb"), std::nullopt);
  EXPECT_EQ(ExternalPeerOf("opencv-odometry"), std::nullopt);
}

TEST(ResolvePeer, APeerThatIsNotInstalledIsOneErrorNamingThePeerFileAndTheExecutable) {
  const std::string orbslam3 = SourcePath("scenarios/peers/orbslam3.yaml");
  {
    const ScopedEnv root("ORBSLAM3_ROOT", nullptr);
    ExpectInputError([&] { ResolvePeer(LoadPeerFile(orbslam3)); }, orbslam3, 0, "root_env", "ORBSLAM3_ROOT is not set",
                     "unset root");
  }
  {
    const ScopedEnv root("ORBSLAM3_ROOT", "/nonexistent/ORB_SLAM3");
    ExpectInputError([&] { ResolvePeer(LoadPeerFile(orbslam3)); }, orbslam3, 0, "executable",
                     "the executable /nonexistent/ORB_SLAM3/Examples/RGB-D/rgbd_tum is not there", "no build");
  }
  TempDir dir;
  WriteText(dir.File("p.yaml"), "executable: bin/slam\ncommand: ['{exe}']\ntrajectory: {file: t}\n");
  ExpectInputError([&] { ResolvePeer(LoadPeerFile(dir.File("p.yaml"))); }, dir.File("p.yaml"), 0, "executable",
                   "not installed", "relative to the peer file");
  WriteText(dir.File("q.yaml"), "executable: " BIMSLAM_STANDIN
                                "\nfiles: {vocabulary: voc.txt}\n"
                                "command: ['{exe}', '{vocabulary}']\ntrajectory: {file: t}\n");
  ExpectInputError([&] { ResolvePeer(LoadPeerFile(dir.File("q.yaml"))); }, dir.File("q.yaml"), 0, "files.vocabulary",
                   "voc.txt is not there", "no vocabulary");
  WriteText(dir.File("voc.txt"), "words\n");
  const ResolvedPeer found = ResolvePeer(LoadPeerFile(dir.File("q.yaml")));
  EXPECT_EQ(found.root, dir.path().string());
  EXPECT_EQ(found.paths.at("exe"), BIMSLAM_STANDIN);
  EXPECT_EQ(found.paths.at("vocabulary"), dir.File("voc.txt"));
  EXPECT_EQ(found.program, BIMSLAM_STANDIN);
  // A wrapper must be installed too.
  WriteText(dir.File("w.yaml"), "executable: " BIMSLAM_STANDIN
                                "\ncommand: [no-such-wrapper-x7, '{exe}']\n"
                                "trajectory: {file: t}\n");
  ExpectInputError([&] { ResolvePeer(LoadPeerFile(dir.File("w.yaml"))); }, dir.File("w.yaml"), 0, "command",
                   "'no-such-wrapper-x7' is not installed (not found in PATH)", "wrapper");
  // The root from its variable, which wins over `root`.
  WriteText(dir.File("r.yaml"),
            "root_env: STANDIN_TEST_ROOT\nroot: /nonexistent\nexecutable: voc.txt\n"
            "command: [/bin/sh]\ntrajectory: {file: t}\n");
  const ScopedEnv root("STANDIN_TEST_ROOT", dir.path().c_str());
  ExpectInputError([&] { ResolvePeer(LoadPeerFile(dir.File("r.yaml"))); }, dir.File("r.yaml"), 0, "executable",
                   "the executable " + dir.File("voc.txt") + " is not there or not executable", "not executable");
}

TEST(SettingsTemplate, FieldsAreFilledAndUnknownOnesNamed) {
  const std::map<std::string, std::string> fields = {{"fx", "383.5"}, {"width", "640"}};
  EXPECT_EQ(FillTemplate("Camera1.fx: {fx}\nCamera.width: {width}\n", fields, "t.yaml", ""),
            "Camera1.fx: 383.5\nCamera.width: 640\n");
  EXPECT_EQ(FillTemplate("m: {a: 1, b: {fx}}\nliteral: {{fx}}\n", fields, "t.yaml", ""),
            "m: {a: 1, b: 383.5}\nliteral: {fx}\n");
  ExpectInputError([&] { FillTemplate("x: {fy}\n", fields, "t.yaml", "k"); }, "t.yaml", 0, "k",
                   "unknown placeholder {fy} (known: fx, width)", "unknown field");
}

TEST(SettingsTemplate, CalibrationFieldsComeFromTheExportsCalibration) {
  TempDir dir;
  WriteText(dir.File("calibration.yaml"),
            "colour: {width: 640, height: 480, fx: 615.5, fy: 615.25, cx: 320, cy: 240.5}\n"
            "baseline_m: 0.05\ndepth_factor: 5000\nfps: 30\n");
  const auto f = CalibrationFields(dir.File("calibration.yaml"));
  EXPECT_EQ(f.at("fx"), "615.5");
  EXPECT_EQ(f.at("fy"), "615.25");
  EXPECT_EQ(f.at("cx"), "320.0");  // reals stay reals
  EXPECT_EQ(f.at("cy"), "240.5");
  EXPECT_EQ(f.at("width"), "640");
  EXPECT_EQ(f.at("height"), "480");
  EXPECT_EQ(f.at("fps"), "30");
  EXPECT_EQ(f.at("baseline_m"), "0.05");
  EXPECT_EQ(f.at("bf"), "30.775");
  EXPECT_EQ(f.at("depth_factor"), "5000.0");
  EXPECT_EQ(f.at("orb_features"), "1250");
  EXPECT_EQ(f.at("orb_scale_factor"), "1.2");
  WriteText(dir.File("bad.yaml"), "colour: {fx: 615}\n");
  ExpectInputError([&] { CalibrationFields(dir.File("bad.yaml")); }, dir.File("bad.yaml"), 0, "colour.fy",
                   "must be a number", "incomplete calibration");
}

TEST(Process, ExitStatusLogWorkingFolderAndEnvironment) {
  TempDir dir;
  ProcessOptions o;
  o.argv = {"/bin/sh", "-c", "echo out; echo err >&2; pwd; echo \"$STANDIN_TEST_VALUE\"; exit 7"};
  o.working_dir = dir.path().string();
  o.environment = {{"STANDIN_TEST_VALUE", "forty-two"}};
  o.log_path = dir.File("log.txt");
  const ProcessOutcome r = RunProcess(o);
  EXPECT_EQ(r.kind, ProcessOutcome::Kind::kExited);
  EXPECT_EQ(r.exit_code, 7);
  EXPECT_FALSE(r.ok());
  const std::string log = ReadText(dir.File("log.txt"));
  EXPECT_NE(log.find("out\n"), std::string::npos) << log;
  EXPECT_NE(log.find("err\n"), std::string::npos) << log;
  EXPECT_NE(log.find(std::filesystem::canonical(dir.path()).string() + "\n"), std::string::npos) << log;
  EXPECT_NE(log.find("forty-two\n"), std::string::npos) << log;
  o.argv = {"/bin/sh", "-c", "exit 0"};
  EXPECT_TRUE(RunProcess(o).ok());
  EXPECT_EQ(ReadText(dir.File("log.txt")), "");  // truncated for the new run
}

TEST(Process, ATimeoutStopsTheProgramAndItsChildren) {
  TempDir dir;
  ProcessOptions o;
  // A wrapper whose child would outlive it: both are in the killed group.
  o.argv = {"/bin/sh", "-c", "sleep 30 & sleep 30; echo never"};
  o.log_path = dir.File("log.txt");
  o.timeout_s = 0.3;
  const auto start = std::chrono::steady_clock::now();
  const ProcessOutcome r = RunProcess(o);
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(r.kind, ProcessOutcome::Kind::kTimedOut);
  EXPECT_GE(elapsed, 0.3);
  EXPECT_LT(elapsed, 5.0);
  EXPECT_EQ(ReadText(dir.File("log.txt")).find("never"), std::string::npos);
}

TEST(Process, SignalsAndFailedStartsAreTold) {
  TempDir dir;
  ProcessOptions o;
  o.log_path = dir.File("log.txt");
  o.argv = {"/bin/sh", "-c", "kill -TERM $$"};
  const ProcessOutcome killed = RunProcess(o);
  EXPECT_EQ(killed.kind, ProcessOutcome::Kind::kSignalled);
  EXPECT_EQ(killed.signal, SIGTERM);
  o.argv = {dir.File("no-such-program")};
  const ProcessOutcome missing = RunProcess(o);
  EXPECT_EQ(missing.kind, ProcessOutcome::Kind::kNotStarted);
  EXPECT_NE(missing.error.find("no-such-program"), std::string::npos) << missing.error;
  o.argv = {"/bin/true"};
  o.working_dir = dir.File("no-such-folder");
  EXPECT_EQ(RunProcess(o).kind, ProcessOutcome::Kind::kNotStarted);
  o.working_dir = "";
  o.log_path = dir.File("no-such-folder/log.txt");
  const ProcessOutcome no_log = RunProcess(o);
  EXPECT_EQ(no_log.kind, ProcessOutcome::Kind::kNotStarted);
  EXPECT_NE(no_log.error.find("cannot open the log"), std::string::npos) << no_log.error;
}

TEST(Process, ExecutablesAreFoundInPathOrByTheirPath) {
  EXPECT_TRUE(FindExecutable("sh"));
  EXPECT_EQ(FindExecutable("/bin/sh"), "/bin/sh");
  EXPECT_FALSE(FindExecutable("no-such-program-x7"));
  EXPECT_FALSE(FindExecutable("/etc/passwd"));  // not executable
  EXPECT_FALSE(FindExecutable("/bin"));         // a folder
}

ExportedFrames ThreeFrames() {
  ExportedFrames f;
  // Associations give microseconds; the truth is exact.
  f.stamps_ns = {0, 66'667'000, 133'333'000};
  f.truth = {{0, Pose()}, {66'666'667, Pose()}, {133'333'333, Pose()}};
  return f;
}

TEST(ExportedFrames, APeersStampsAreMatchedToTheFramesExactTimes) {
  const ExportedFrames frames = ThreeFrames();
  const Pose moved(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 2, 3));
  // ORB-SLAM3 writes the association's stamp with 6 decimals; other programs may round.
  const StampedTrajectory got = OnExportedFrames({{133'333'000, moved}, {66'667'100, Pose()}}, frames, "t.txt");
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].t_ns, 66'666'667);
  EXPECT_EQ(got[1].t_ns, 133'333'333);
  EXPECT_TRUE(got[1].T_w_c.IsApprox(moved));
  ExpectInputError(
      [&] {
        OnExportedFrames({{40'000'000, Pose()}}, frames, "t.txt");
      },
      "t.txt", 0, "", "the time 0.040000000 is no frame of the export", "between frames");
  ExpectInputError(
      [&] {
        OnExportedFrames({{0, Pose()}, {100, Pose()}}, frames, "t.txt");
      },
      "t.txt", 0, "", "two poses for the frame at 0.000000000", "twice");
}

TEST(ExportedFrames, AreReadFromTheAssociationsAndTheGroundTruth) {
  TempDir dir;
  WriteText(dir.File("associations.txt"),
            "0.000000 rgb/0.000000.png 0.000000 depth/0.000000.png\n"
            "0.066667 rgb/0.066667.png 0.066667 depth/0.066667.png\n");
  WriteText(dir.File("groundtruth.txt"), "# truth\n0.000000000 0 0 0 0 0 0 1\n0.066666667 1 0 0 0 0 0 1\n");
  const ExportedFrames f = ReadExportedFrames(dir.path().string());
  EXPECT_EQ(f.stamps_ns, (std::vector<std::int64_t>{0, 66'667'000}));
  ASSERT_EQ(f.truth.size(), 2u);
  EXPECT_EQ(f.truth[1].t_ns, 66'666'667);
  WriteText(dir.File("groundtruth.txt"), "0.000000000 0 0 0 0 0 0 1\n");
  ExpectInputError([&] { ReadExportedFrames(dir.path().string()); }, dir.path().string(), 0, "",
                   "different numbers of frames", "short truth");
}

}  // namespace
}  // namespace bimslam::bench
