#include "bimslam/core/trajectory_io.h"

#include <gtest/gtest.h>

#include <sstream>

#include "bimslam/core/input_error.h"
#include "support/test_support.h"

namespace bimslam {
namespace {

using testing::ReadText;
using testing::TempDir;
using testing::WriteText;

TEST(TrajectoryIo, SecondsParseExactlyToNanoseconds) {
  std::int64_t ns = 0;
  ASSERT_TRUE(ParseSecondsToNs("1305031102.175304", &ns));
  EXPECT_EQ(ns, 1305031102175304000);
  ASSERT_TRUE(ParseSecondsToNs("0.000000001", &ns));
  EXPECT_EQ(ns, 1);
  ASSERT_TRUE(ParseSecondsToNs("12", &ns));
  EXPECT_EQ(ns, 12000000000);
  ASSERT_TRUE(ParseSecondsToNs("-1.5", &ns));
  EXPECT_EQ(ns, -1500000000);
  ASSERT_TRUE(ParseSecondsToNs("1.0000000015", &ns));  // rounds to the nearest nanosecond
  EXPECT_EQ(ns, 1000000002);
  EXPECT_FALSE(ParseSecondsToNs("1.2.3", &ns));
  EXPECT_FALSE(ParseSecondsToNs("abc", &ns));
  EXPECT_FALSE(ParseSecondsToNs("", &ns));
  EXPECT_FALSE(ParseSecondsToNs("1e9", &ns));
  EXPECT_EQ(FormatNsAsSeconds(1305031102175304000), "1305031102.175304000");
  EXPECT_EQ(FormatNsAsSeconds(-1500000000), "-1.500000000");
}

StampedTrajectory Sample() {
  StampedTrajectory t;
  for (int i = 0; i < 20; ++i) {
    Pose::Vector6 xi;
    xi << 0.1 * i, -0.05 * i, 1.0 + 0.01 * i, 0.03 * i, -0.02 * i, 0.1 * i;
    t.push_back({1305031102175304000 + i * 33333333, Pose::Exp(xi)});
  }
  return t;
}

TEST(TrajectoryIo, RoundTripIsExact) {
  TempDir dir;
  const std::string first = dir.File("a.txt"), second = dir.File("b.txt");
  WriteTumTrajectory(first, Sample());
  const StampedTrajectory read = ReadTumTrajectory(first);
  ASSERT_EQ(read.size(), Sample().size());
  WriteTumTrajectory(second, read);
  EXPECT_EQ(ReadText(first), ReadText(second));
  const StampedTrajectory again = ReadTumTrajectory(second);
  for (size_t i = 0; i < read.size(); ++i) {
    EXPECT_EQ(again[i].t_ns, Sample()[i].t_ns);
    EXPECT_EQ(again[i].T_w_c.translation(), read[i].T_w_c.translation());
    EXPECT_EQ(again[i].T_w_c.quaternion().coeffs(), read[i].T_w_c.quaternion().coeffs());
    EXPECT_TRUE(read[i].T_w_c.IsApprox(Sample()[i].T_w_c, 1e-9, 1e-8));
  }
}

TEST(TrajectoryIo, CommentsAndBlankLinesAreAllowed) {
  std::istringstream in("# ground truth\n\n1.0 1 2 3 0 0 0 1  # first\n   \n2.5 0 0 0 0 0 1 0\n");
  const StampedTrajectory t = ParseTumTrajectory(in, "mem.txt");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[1].t_ns, 2500000000);
  EXPECT_EQ(t[0].T_w_c.translation(), Eigen::Vector3d(1, 2, 3));
}

void ExpectLineError(const std::string& text, int line, const std::string& words) {
  std::istringstream in(text);
  try {
    ParseTumTrajectory(in, "traj.txt");
    FAIL() << "no error for: " << text;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "traj.txt");
    EXPECT_EQ(e.line(), line);
    EXPECT_NE(std::string(e.what()).find("traj.txt:" + std::to_string(line)), std::string::npos);
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST(TrajectoryIo, MalformedLinesNameFileAndLine) {
  ExpectLineError("1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1\n", 2, "expected 8 fields");
  ExpectLineError("# c\n1 0 0 x 0 0 0 1\n", 2, "'x' is not a finite number");
  ExpectLineError("1 0 0 0 0 0 0 nan\n", 1, "not a finite number");
  ExpectLineError("t 0 0 0 0 0 0 1\n", 1, "timestamp 't'");
  ExpectLineError("1 0 0 0 0 0 0 2\n", 1, "quaternion norm");
}

TEST(TrajectoryIo, MissingFileIsAnError) { EXPECT_THROW(ReadTumTrajectory("/nonexistent/trajectory.txt"), InputError); }

TEST(TrajectoryIo, ReadsRealTumFiles) {
  const std::string path = testing::SharedData("trajectories/freiburg1_xyz-groundtruth.txt");
  BIMSLAM_REQUIRE_SHARED(path);
  const StampedTrajectory t = ReadTumTrajectory(path);
  // One pose per non-comment line of the file.
  std::istringstream lines(ReadText(path));
  size_t expected = 0;
  for (std::string line; std::getline(lines, line);) {
    if (!line.empty() && line[0] != '#') ++expected;
  }
  EXPECT_EQ(t.size(), expected);
  for (size_t i = 1; i < t.size(); ++i) EXPECT_GT(t[i].t_ns, t[i - 1].t_ns);
}

}  // namespace
}  // namespace bimslam
