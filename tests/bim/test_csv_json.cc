#include <gtest/gtest.h>

#include <sstream>

#include "bimslam/bim/io.h"
#include "support/test_support.h"

namespace bimslam::bim {
namespace {

using bimslam::testing::ReadText;
using bimslam::testing::SharedData;
using bimslam::testing::SourcePath;
using bimslam::testing::TempDir;
using bimslam::testing::WriteText;

Model Demo() { return LoadJson(SourcePath("scenarios/bim/demo-site.json")); }

void ExpectSameModel(const Model& a, const Model& b, double tolerance) {
  ASSERT_EQ(a.walls.size(), b.walls.size());
  for (size_t i = 0; i < a.walls.size(); ++i) {
    const Wall& x = a.walls[i];
    const Wall& y = b.walls[i];
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.storey, y.storey);
    EXPECT_LE((x.start - y.start).norm(), tolerance) << x.id;
    EXPECT_LE((x.end - y.end).norm(), tolerance) << x.id;
    EXPECT_LE((x.normal - y.normal).norm(), tolerance) << x.id;
    EXPECT_NEAR(x.height, y.height, tolerance) << x.id;
    EXPECT_NEAR(x.thickness, y.thickness, tolerance) << x.id;
  }
}

TEST(Json, BundledDemoModelLoads) {
  const Model m = Demo();
  EXPECT_EQ(m.walls.size(), 7u);
  EXPECT_EQ(m.storeys.size(), 1u);
  EXPECT_EQ(m.FindWall("W05")->openings.size(), 3u);
  EXPECT_TRUE(m.Validate().empty());
}

TEST(Json, WriteThenReadIsLossless) {
  Model m = Demo();
  m.skipped.push_back({"abc", "IfcWall", "sloped: main faces lean 8 deg from vertical"});
  m.walls[2].start.x() = 0.1 + 0.2;  // a value with no short decimal form
  m.walls[2].normal = Wall::NormalFor(m.walls[2].start, m.walls[2].end);
  m.perturbation.push_back({"W01", false, 0.123456789012345, -0.0871});
  const std::string text = ToJson(m);
  const Model back = ParseJson(text, "mem.json");
  ExpectSameModel(m, back, 0.0);  // bit for bit
  EXPECT_EQ(ToJson(back), text);
  ASSERT_EQ(back.skipped.size(), 1u);
  EXPECT_EQ(back.skipped[0].reason, m.skipped[0].reason);
  ASSERT_EQ(back.perturbation.size(), 1u);
  EXPECT_EQ(back.perturbation[0].offset, 0.123456789012345);
  EXPECT_EQ(back.walls[0].openings.size(), m.walls[0].openings.size());
  EXPECT_EQ(back.walls[0].openings[1].width, m.walls[0].openings[1].width);
}

TEST(Json, RealIfcModelRoundTripsLosslessly) {
  const std::string path = SharedData("ifc/duplex.ifc");
  BIMSLAM_REQUIRE_SHARED(path);
  const Model m = LoadIfc(path);
  const Model back = ParseJson(ToJson(m), "mem.json");
  ExpectSameModel(m, back, 0.0);
  EXPECT_EQ(back.storeys.size(), m.storeys.size());
  EXPECT_EQ(back.skipped.size(), m.skipped.size());
}

void ExpectJsonError(const std::string& text, const std::string& key, const std::string& words) {
  try {
    ParseJson(text, "bad.json");
    FAIL() << "no error for " << text;
  } catch (const LoadError& e) {
    EXPECT_EQ(e.file(), "bad.json");
    EXPECT_EQ(e.key(), key) << e.what();
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST(Json, StrictReadingNamesTheKey) {
  const std::string head = R"({"format": "bimslam-bim", "version": 1, )";
  const std::string wall = R"({"id": "a", "start": [0, 0, 0], "end": [4, 0, 0], "height": 3, "thickness": 0.2)";
  ExpectJsonError(head + R"("walls": [], "colour": 1})", "colour", "unknown key");
  ExpectJsonError(head + R"("walls": [)" + wall + R"(, "hieght": 3}]})", "walls[0].hieght", "unknown key");
  ExpectJsonError(head + R"("walls": [{"id": "a", "start": [0, 0], "end": [4, 0, 0], "height": 3,
                  "thickness": 0.2}]})",
                  "walls[0].start", "3 numbers");
  ExpectJsonError(head + R"("walls": [)" + wall + R"(, "normal": [0, -1, 0]}]})", "walls[0]", "normal");
  ExpectJsonError(R"({"format": "other", "version": 1, "walls": []})", "format", "not a bimslam");
  ExpectJsonError(head + R"("walls": [{"id": "a"}]})", "walls[0].start", "missing");
  ExpectJsonError(head + R"("walls": [)" + wall + R"(, "height": "3"}]})", "walls[0].height", "must be a number");
}

TEST(Json, SyntaxErrorNamesTheLine) {
  try {
    ParseJson("{\n  \"format\": \"bimslam-bim\",\n  \"version\": 1,\n  oops\n}", "bad.json");
    FAIL();
  } catch (const LoadError& e) {
    EXPECT_EQ(e.line(), 4) << e.what();
  }
}

TEST(Csv, ReadsTheIvsGraphsLayout) {
  // An 8 m wall along +x at y = 2 (normal +y), 0.2 m thick: its footprint box starts at
  // (1, 1.9); a wall along y (normal -x) from (5, 0) to (5, 6).
  std::istringstream in(
      "TAG,X-min,Y-min,Z-min,X-nor,Y-nor,Length,thickness\n"
      "w1,1,1.9,0,0,1,8,0.2\n"
      "w2,4.9,0,0.5,-1,0,6,0.2\n");
  const Model m = ParseCsv(in, "walls.csv");
  ASSERT_EQ(m.walls.size(), 2u);
  const Wall& w1 = m.walls[0];
  EXPECT_LT((w1.start - Eigen::Vector3d(1, 2, 0)).norm(), 1e-12);
  EXPECT_LT((w1.end - Eigen::Vector3d(9, 2, 0)).norm(), 1e-12);
  EXPECT_EQ(w1.normal, Eigen::Vector3d(0, 1, 0));
  EXPECT_DOUBLE_EQ(w1.height, 3.0);  // the format has no height: the documented default
  const Wall& w2 = m.walls[1];
  // Normal -x: the centre line runs along (n_y, -n_x) = +y.
  EXPECT_LT((w2.start - Eigen::Vector3d(5, 0, 0.5)).norm(), 1e-12);
  EXPECT_LT((w2.end - Eigen::Vector3d(5, 6, 0.5)).norm(), 1e-12);
}

TEST(Csv, WriteThenReadRoundTrips) {
  TempDir dir;
  Model m = Demo();
  m.walls[1].storey = "";
  SaveCsv(dir.File("demo.csv"), m);
  const Model back = LoadCsv(dir.File("demo.csv"));
  ExpectSameModel(m, back, 1e-12);
  // Diagonal walls too, where the footprint's box corner is off the wall.
  Model diagonal;
  Wall w = m.walls[0];
  w.start = {1, 1, 0};
  w.end = {-2, 5, 0};
  w.normal = Wall::NormalFor(w.start, w.end);
  diagonal.walls = {w};
  SaveCsv(dir.File("diag.csv"), diagonal);
  ExpectSameModel(diagonal, LoadCsv(dir.File("diag.csv")), 1e-12);
}

void ExpectCsvError(const std::string& text, int line, const std::string& words) {
  std::istringstream in(text);
  try {
    ParseCsv(in, "walls.csv");
    FAIL() << "no error for " << text;
  } catch (const LoadError& e) {
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find("walls.csv:" + std::to_string(line)), std::string::npos);
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST(Csv, BadInputNamesFileAndLine) {
  const std::string header = "TAG,X-min,Y-min,Z-min,X-nor,Y-nor,Length,thickness\n";
  ExpectCsvError("TAG,X-min,Y-min,Z-min,X-nor,Y-nor,Length\n", 1, "missing column 'thickness'");
  ExpectCsvError("TAG,X-min,Y-min,Z-min,X-nor,Length,Y-nor,thickness\n", 1, "expected 'Y-nor'");
  ExpectCsvError(header + "w1,1,1.9,0,0,1,8,0.2\nw2,1,abc,0,0,1,8,0.2\n", 3, "'abc' is not");
  ExpectCsvError(header + "w1,1,1.9,0,0,1,8\n", 2, "expected 8 cells");
  ExpectCsvError(header + "w1,1,1.9,0,0,0.5,8,0.2\n", 2, "not a unit vector");
  ExpectCsvError(header + "w1,1,1.9,0,0,1,-8,0.2\n", 2, "Length must be positive");
  ExpectCsvError(header.substr(0, header.size() - 1) + ",Colour\n", 1, "unknown column");
}

}  // namespace
}  // namespace bimslam::bim
