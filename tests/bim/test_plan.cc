#include "bimslam/bim/plan.h"

#include <gtest/gtest.h>

#include <regex>

#include "bimslam/bim/io.h"
#include "support/test_support.h"

namespace bimslam::bim {
namespace {

using bimslam::testing::ReadText;
using bimslam::testing::SourcePath;
using bimslam::testing::TempDir;

std::uint32_t BigEndian32(const std::string& bytes, size_t at) {
  return (std::uint32_t(std::uint8_t(bytes[at])) << 24) | (std::uint32_t(std::uint8_t(bytes[at + 1])) << 16) |
         (std::uint32_t(std::uint8_t(bytes[at + 2])) << 8) | std::uint32_t(std::uint8_t(bytes[at + 3]));
}

TEST(Plan, PngHasThePlanShape) {
  const Model m = LoadJson(SourcePath("scenarios/bim/demo-site.json"));
  TempDir dir;
  PlanOptions options;
  options.max_size_px = 1200;
  WritePlan(m, dir.File("plan.png"), options);
  const std::string png = ReadText(dir.File("plan.png"));
  ASSERT_GT(png.size(), 24u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  // The 12.25 x 8.25 m footprint scaled to 1200 px on its long side, plus margins and bands.
  const double scale = 1200.0 / 12.25;
  EXPECT_EQ(BigEndian32(png, 16), static_cast<std::uint32_t>(std::ceil(12.25 * scale)) + 120);
  EXPECT_EQ(BigEndian32(png, 20), static_cast<std::uint32_t>(std::ceil(8.25 * scale)) + 120 + 90);
}

TEST(Plan, SvgHasEveryWallIdOpeningAndTheScaleBar) {
  const Model m = LoadJson(SourcePath("scenarios/bim/demo-site.json"));
  const std::string svg = PlanSvg(m);
  size_t openings = 0;
  for (const Wall& w : m.walls) {
    EXPECT_NE(svg.find("<g id=\"wall-" + w.id + "\">"), std::string::npos) << w.id;
    EXPECT_NE(svg.find(">" + w.id + "</text>"), std::string::npos) << w.id;
    openings += w.openings.size();
  }
  const std::regex door(R"re(class="(door|window|opening)")re");
  EXPECT_EQ(
      static_cast<size_t>(std::distance(std::sregex_iterator(svg.begin(), svg.end(), door), std::sregex_iterator())),
      openings);
  EXPECT_NE(svg.find(" m</text>"), std::string::npos);
}

TEST(Plan, UnknownFormatIsAnErrorAndWritesNothing) {
  const Model m = LoadJson(SourcePath("scenarios/bim/demo-site.json"));
  TempDir dir;
  EXPECT_THROW(WritePlan(m, dir.File("plan.jpg")), InputError);
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

}  // namespace
}  // namespace bimslam::bim
