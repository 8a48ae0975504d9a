#include <gtest/gtest.h>

#include <regex>

#include "bimslam/bim/io.h"
#include "support/test_support.h"

namespace bimslam::bim {
namespace {

using bimslam::testing::ReadText;
using bimslam::testing::SharedData;
using bimslam::testing::TempDir;
using bimslam::testing::WriteText;

// Wall entities counted straight from the STEP text, independently of IFC++.
size_t CountWallEntities(const std::string& text) {
  static const std::regex kWall(R"(=\s*IFCWALL(STANDARDCASE|ELEMENTEDCASE)?\s*\()", std::regex::icase);
  return std::distance(std::sregex_iterator(text.begin(), text.end(), kWall), std::sregex_iterator());
}

class SharedIfcModel : public ::testing::TestWithParam<const char*> {};

TEST_P(SharedIfcModel, EveryWallEntityIsLoadedOrSkippedWithAReason) {
  const std::string path = SharedData(std::string("ifc/") + GetParam());
  BIMSLAM_REQUIRE_SHARED(path);
  const Model model = LoadIfc(path);
  EXPECT_EQ(model.walls.size() + model.skipped.size(), CountWallEntities(ReadText(path)));
  EXPECT_FALSE(model.walls.empty());
  EXPECT_FALSE(model.storeys.empty());
  EXPECT_TRUE(model.Validate().empty());
  for (const SkippedElement& s : model.skipped) {
    EXPECT_FALSE(s.reason.empty()) << s.id;
    EXPECT_NE(s.type.find("IfcWall"), std::string::npos) << s.type;
  }
  for (const Wall& w : model.walls) {
    // Plausible building dimensions, in metres (a wrong unit factor is off by 1000).
    EXPECT_GT(w.thickness, 0.05) << w.id;
    EXPECT_LT(w.thickness, 1.0) << w.id;
    EXPECT_GT(w.height, 0.1) << w.id;  // parapets and upstands are walls too
    EXPECT_LT(w.height, 12.0) << w.id;
    EXPECT_GT(w.length(), 0.05) << w.id;
    EXPECT_LT(w.length(), 60.0) << w.id;
    EXPECT_EQ(w.id.size(), 22u) << "IFC GlobalIds have 22 characters: " << w.id;
    EXPECT_NE(model.FindStorey(w.storey), nullptr) << w.id << " storey " << w.storey;
    for (const Opening& o : w.openings) {
      EXPECT_GT(o.width, 0.3) << o.id;
      EXPECT_GT(o.height, 0.3) << o.id;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(All, SharedIfcModel,
                         ::testing::Values("IfcOpenHouse_IFC4.ifc", "AC20-FZK-Haus.ifc", "duplex.ifc",
                                           "ISSUE_171_IfcSurfaceCurveSweptAreaSolid.ifc", "example.ifc",
                                           "tested_sample_project.ifc"));

TEST(IfcLoader, IfcOpenHouseNorthWall) {
  const std::string path = SharedData("ifc/IfcOpenHouse_IFC4.ifc");
  BIMSLAM_REQUIRE_SHARED(path);
  const Model model = LoadIfc(path);
  EXPECT_EQ(model.schema, "IFC4");
  EXPECT_EQ(model.units, "mm");
  const Wall* north = nullptr;
  for (const Wall& w : model.walls) {
    if (std::abs(w.centroid().y() - 5.0) < 0.3 && std::abs(w.normal.y()) > 0.99) north = &w;
  }
  ASSERT_NE(north, nullptr);
  EXPECT_NEAR(std::min(north->start.x(), north->end.x()), -5.0, 1e-6);
  EXPECT_NEAR(std::max(north->start.x(), north->end.x()), 5.0, 1e-6);
  EXPECT_NEAR(north->length(), 10.0, 1e-6);
  EXPECT_NEAR(north->thickness, 0.36, 1e-6);
  EXPECT_NEAR(north->height, 3.0, 1e-6);
  EXPECT_NEAR(north->base_elevation(), 0.0, 1e-6);
}

TEST(IfcLoader, OpeningsComeFromVoidsRelations) {
  const std::string path = SharedData("ifc/AC20-FZK-Haus.ifc");
  BIMSLAM_REQUIRE_SHARED(path);
  const Model model = LoadIfc(path);
  size_t doors = 0, windows = 0;
  for (const Wall& w : model.walls) {
    for (const Opening& o : w.openings) {
      doors += o.kind == OpeningKind::kDoor;
      windows += o.kind == OpeningKind::kWindow;
      if (o.kind == OpeningKind::kDoor) {
        EXPECT_NEAR(o.sill, 0.0, 0.05) << o.id;
      }
      if (o.kind == OpeningKind::kWindow) {
        EXPECT_GT(o.sill, 0.3) << o.id;
      }
    }
  }
  EXPECT_GE(doors, 3u);
  EXPECT_GE(windows, 5u);
}

TEST(IfcLoader, MultiStoreyModelKeepsStoreys) {
  const std::string path = SharedData("ifc/duplex.ifc");
  BIMSLAM_REQUIRE_SHARED(path);
  const Model model = LoadIfc(path);
  EXPECT_EQ(model.schema, "IFC2X3");
  EXPECT_EQ(model.storeys.size(), 4u);
  for (size_t i = 1; i < model.storeys.size(); ++i) {
    EXPECT_GE(model.storeys[i].elevation, model.storeys[i - 1].elevation);
  }
  // Walls start within their storey's band: not far below its elevation (foundations reach
  // down), and below the next storey's.
  for (const Wall& w : model.walls) {
    const auto s =
        std::find_if(model.storeys.begin(), model.storeys.end(), [&](const Storey& x) { return x.id == w.storey; });
    ASSERT_NE(s, model.storeys.end()) << w.id;
    EXPECT_GE(w.base_elevation(), s->elevation - 1.5) << w.id;
    if (s + 1 != model.storeys.end()) {
      EXPECT_LT(w.base_elevation(), (s + 1)->elevation) << w.id;
    }
  }
  const Model level1 = model.OnlyStorey(model.storeys[1].id);
  EXPECT_GT(level1.walls.size(), 5u);
  EXPECT_LT(level1.walls.size(), model.walls.size());
}

void ExpectLoadError(const std::string& path, const std::string& words) {
  try {
    LoadModel(path);
    FAIL() << "no error for " << path;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST(IfcLoader, TruncatedFileIsAnError) {
  const std::string source = SharedData("ifc/IfcOpenHouse_IFC4.ifc");
  BIMSLAM_REQUIRE_SHARED(source);
  TempDir dir;
  const std::string text = ReadText(source);
  WriteText(dir.File("cut.ifc"), text.substr(0, text.size() / 2));
  ExpectLoadError(dir.File("cut.ifc"), "truncated");
}

TEST(IfcLoader, FileThatIsNotIfcIsAnError) {
  TempDir dir;
  WriteText(dir.File("plan.ifc"), "this is a PDF, honestly\n");
  ExpectLoadError(dir.File("plan.ifc"), "not an IFC file");
  WriteText(dir.File("empty.ifc"), "");
  ExpectLoadError(dir.File("empty.ifc"), "not an IFC file");
}

TEST(IfcLoader, IfcWithoutWallsIsAnError) {
  TempDir dir;
  WriteText(dir.File("nowalls.ifc"),
            "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION((''),'2;1');\n"
            "FILE_NAME('nowalls.ifc','2026-01-01T00:00:00',(''),(''),'','','');\n"
            "FILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n"
            "#1=IFCPROJECT('0YvctVUKr0kugbFTf53O9L',$,'Empty',$,$,$,$,$,$);\n"
            "ENDSEC;\nEND-ISO-10303-21;\n");
  ExpectLoadError(dir.File("nowalls.ifc"), "no wall entities");
}

TEST(IfcLoader, MissingFileAndUnknownExtension) {
  ExpectLoadError("/nonexistent/model.ifc", "no such file");
  TempDir dir;
  WriteText(dir.File("model.dwg"), "x");
  ExpectLoadError(dir.File("model.dwg"), "unknown BIM format");
}

}  // namespace
}  // namespace bimslam::bim
