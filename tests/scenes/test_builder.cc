#include "bimslam/scenes/builder.h"

#include <gtest/gtest.h>

#include "bimslam/bim/io.h"
#include "bimslam/bim/perturb.h"
#include "bimslam/core/input_error.h"
#include "bimslam/scenes/floor_plan.h"
#include "bimslam/scenes/gltf_io.h"
#include "scene_test_support.h"
#include "support/test_support.h"

namespace bimslam::scenes {
namespace {

FloorPlan PresetPlan(const std::string& name, std::uint64_t seed = 0) {
  FloorPlanOptions options = FindPreset(name).plan;
  options.seed += seed;
  return GenerateFloorPlan(options);
}

Scene Build(const FloorPlan& plan, Stage stage, std::uint64_t seed = 1) {
  SceneOptions options;
  options.stage = stage;
  options.seed = seed;
  return BuildScene(plan.model, plan.spaces, options);
}

const Stage kStages[] = {Stage::kFinished, Stage::kCsEarly, Stage::kCsMid, Stage::kCsFurn};

TEST(SceneBuilder, SameInputsGiveByteIdenticalGlb) {
  const FloorPlan plan = PresetPlan("cs2-mid");
  for (Stage stage : kStages) {
    EXPECT_EQ(ToGlb(Build(plan, stage, 7)), ToGlb(Build(plan, stage, 7))) << ToString(stage);
  }
}

TEST(SceneBuilder, AnotherSeedMovesWallsAndClutter) {
  const FloorPlan plan = PresetPlan("cs1");
  const Scene a = Build(plan, Stage::kCsEarly, 1), b = Build(plan, Stage::kCsEarly, 2);
  EXPECT_NE(a.walls[0].offset_m, b.walls[0].offset_m);
  std::vector<Eigen::Vector3f> clutter_a, clutter_b;
  for (const Mesh& m : a.meshes)
    if (m.label.wall_index < 0 && !m.positions.empty()) clutter_a.push_back(m.positions[0]);
  for (const Mesh& m : b.meshes)
    if (m.label.wall_index < 0 && !m.positions.empty()) clutter_b.push_back(m.positions[0]);
  EXPECT_NE(clutter_a, clutter_b);
}

TEST(SceneBuilder, EveryWallFaceIsRealisedWithItsOpeningsCut) {
  for (const Preset& preset : Presets()) {
    const FloorPlan plan = PresetPlan(preset.name);
    for (Stage stage : kStages) {
      const Scene scene = Build(plan, stage);
      for (size_t i = 0; i < plan.model.walls.size(); ++i) {
        const bim::Wall& w = plan.model.walls[i];
        const WallBuild& b = scene.walls[i];
        ASSERT_NE(b.state, WallBuild::State::kMissing);
        if (b.studs_only) {
          EXPECT_EQ(testing::FaceArea(scene, i, +1), 0.0);
          continue;
        }
        double expected = w.length() * w.height;
        for (const bim::Opening& o : w.openings) expected -= o.width * o.height;
        // Geometry is stored in float: relative error ~1e-7 per coordinate.
        EXPECT_NEAR(testing::FaceArea(scene, i, +1), expected, 1e-4 * expected) << w.id;
        EXPECT_NEAR(testing::FaceArea(scene, i, -1), expected, 1e-4 * expected) << w.id;
      }
    }
  }
}

TEST(SceneBuilder, FacesLieOnTheAsBuiltPlanes) {
  const FloorPlan plan = PresetPlan("office1");
  SceneOptions options;
  options.deviations = {{"W03", 0.2, 0.05}};
  const Scene scene = BuildScene(plan.model, plan.spaces, options);
  const size_t i = *plan.model.WallIndex("W03");
  const WallBuild& b = scene.walls[i];
  EXPECT_EQ(b.state, WallBuild::State::kDeviated);
  EXPECT_GT(std::abs(b.offset_m), 0.19);
  // Expected as-built face A: planned wall moved by the recorded offset and turned by the angle.
  const bim::Wall w = bim::Moved(plan.model.walls[i], b.offset_m, b.angle_rad);
  size_t checked = 0;
  for (const Mesh& m : scene.meshes) {
    if (m.label.wall_index != static_cast<int>(i) || m.label.face == 0) continue;
    const Plane face = w.face(m.label.face);
    for (const auto& p : m.positions) {
      EXPECT_NEAR(face.SignedDistance(p.cast<double>()), 0.0, 1e-5);  // float positions ~10 m
      ++checked;
    }
    for (const auto& n : m.normals) EXPECT_GT(n.cast<double>().dot(face.normal()), 0.9999);
  }
  EXPECT_GT(checked, 8u);
}

TEST(SceneBuilder, DoorsAreOpenForARayThroughTheirCentre) {
  for (const Preset& preset : Presets()) {
    const FloorPlan plan = PresetPlan(preset.name, 3);
    for (Stage stage : kStages) {
      const Scene scene = Build(plan, stage, 5);
      size_t doors = 0;
      for (const bim::Wall& w : plan.model.walls) {
        for (const bim::Opening& o : w.openings) {
          if (o.kind != bim::OpeningKind::kDoor) continue;
          const Eigen::Vector3d centre =
              w.start + (o.offset + o.width / 2) * w.direction() + Eigen::Vector3d(0, 0, o.sill + o.height / 2);
          EXPECT_FALSE(testing::SegmentHitsScene(scene, centre - 1.0 * w.normal, centre + 1.0 * w.normal))
              << preset.name << " " << ToString(stage) << " door " << o.id;
          ++doors;
        }
      }
      EXPECT_GE(doors, plan.spaces.size());
    }
  }
}

TEST(SceneBuilder, WallsBlockRaysAwayFromOpenings) {
  // The check above means something: the same ray through solid wall is blocked.
  const FloorPlan plan = PresetPlan("office1");
  const Scene scene = Build(plan, Stage::kFinished);
  const bim::Wall& w = plan.model.walls[0];
  const Eigen::Vector3d p = w.start + 0.2 * w.direction() + Eigen::Vector3d(0, 0, 0.5);
  EXPECT_TRUE(testing::SegmentHitsScene(scene, p - w.normal, p + w.normal));
}

TEST(SceneBuilder, MissingAndPartialWallsAreRecordedAndBuiltSo) {
  const FloorPlan plan = PresetPlan("cs3-furn");
  SceneOptions options;
  options.stage = Stage::kCsEarly;
  options.not_built = {"W02"};
  options.partial = {"W05"};
  options.not_built_fraction = 0.2;
  const Scene scene = BuildScene(plan.model, plan.spaces, options);
  size_t missing = 0;
  for (size_t i = 0; i < scene.walls.size(); ++i) {
    const WallBuild& b = scene.walls[i];
    if (b.state == WallBuild::State::kMissing) {
      ++missing;
      for (const Mesh& m : scene.meshes) EXPECT_NE(m.label.wall_index, static_cast<int>(i));
    }
  }
  EXPECT_EQ(scene.walls[*plan.model.WallIndex("W02")].state, WallBuild::State::kMissing);
  // round(0.2 * the 11 walls not named) = 2 more.
  EXPECT_EQ(missing, 3u);
  const size_t p = *plan.model.WallIndex("W05");
  const WallBuild& b = scene.walls[p];
  EXPECT_EQ(b.state, WallBuild::State::kPartial);
  EXPECT_LT(b.built_length_fraction * b.built_height_fraction, 0.71);
  const bim::Wall& w = plan.model.walls[p];
  EXPECT_LT(testing::FaceArea(scene, p, +1), 0.71 * w.length() * w.height);
  EXPECT_GT(testing::FaceArea(scene, p, +1), 0.0);
}

TEST(SceneBuilder, LabelsAreComplete) {
  const FloorPlan plan = PresetPlan("office2");
  const Scene scene = Build(plan, Stage::kFinished);
  std::map<SemanticClass, int> classes;
  for (const Mesh& m : scene.meshes) {
    EXPECT_NE(m.label.semantic, SemanticClass::kUnknown) << m.name;
    EXPECT_GT(m.label.instance, 0u) << m.name;
    EXPECT_LT(m.material, scene.materials.size());
    EXPECT_EQ(m.positions.size(), m.normals.size());
    EXPECT_EQ(m.positions.size(), m.uvs.size());
    EXPECT_FALSE(m.triangles.empty()) << m.name;
    EXPECT_LT(m.label.wall_index, static_cast<int>(plan.model.walls.size())) << m.name;
    ++classes[m.label.semantic];
  }
  for (SemanticClass c : {SemanticClass::kWall, SemanticClass::kFloor, SemanticClass::kCeiling,
                          SemanticClass::kFurniture, SemanticClass::kFixture, SemanticClass::kWindow}) {
    EXPECT_GT(classes[c], 0) << ToString(c);
  }
  EXPECT_GT(scene.lights.size(), plan.spaces.size());
}

TEST(SceneBuilder, StagesHaveTheirOwnContent) {
  const FloorPlan plan = PresetPlan("cs2-mid");
  const auto has = [](const Scene& s, SemanticClass c) {
    for (const Mesh& m : s.meshes)
      if (m.label.semantic == c) return true;
    return false;
  };
  const Scene early = Build(plan, Stage::kCsEarly), mid = Build(plan, Stage::kCsMid),
              furn = Build(plan, Stage::kCsFurn), finished = Build(plan, Stage::kFinished);
  EXPECT_TRUE(has(early, SemanticClass::kPipe));
  EXPECT_TRUE(has(early, SemanticClass::kScaffold));
  EXPECT_TRUE(has(mid, SemanticClass::kBoardStack));
  EXPECT_FALSE(has(finished, SemanticClass::kPipe));
  EXPECT_TRUE(has(furn, SemanticClass::kFurniture));
  EXPECT_FALSE(has(early, SemanticClass::kFurniture));
}

TEST(SceneBuilder, BadInputIsAnError) {
  const FloorPlan plan = PresetPlan("office1");
  bim::Model empty = plan.model;
  empty.walls.clear();
  EXPECT_THROW(BuildScene(empty, {}, {}), InputError);
  SceneOptions options;
  options.not_built = {"W99"};
  EXPECT_THROW(BuildScene(plan.model, plan.spaces, options), InputError);
  options = SceneOptions{};
  options.partial_fraction = 1.5;
  EXPECT_THROW(BuildScene(plan.model, plan.spaces, options), InputError);
}

TEST(SceneBuilder, RealIfcModelsBuildStoreyByStorey) {
  const char* models[] = {
      "IfcOpenHouse_IFC4.ifc", "AC20-FZK-Haus.ifc",        "duplex.ifc", "ISSUE_171_IfcSurfaceCurveSweptAreaSolid.ifc",
      "example.ifc",           "tested_sample_project.ifc"};
  for (const char* name : models) {
    const std::string path = bimslam::testing::SharedData(std::string("ifc/") + name);
    BIMSLAM_REQUIRE_SHARED(path);
    const bim::Model model = bim::LoadIfc(path);
    size_t built = 0;
    for (const bim::Storey& storey : model.storeys) {
      const bim::Model one = model.OnlyStorey(storey.id);
      if (one.walls.empty()) continue;
      SceneOptions options;
      options.stage = Stage::kCsEarly;
      const Scene scene = BuildScene(one, {}, options);
      for (size_t i = 0; i < one.walls.size(); ++i) {
        EXPECT_GT(testing::FaceArea(scene, i, +1), 0.0) << name << " " << one.walls[i].id;
        EXPECT_GT(testing::FaceArea(scene, i, -1), 0.0) << name << " " << one.walls[i].id;
      }
      ++built;
    }
    EXPECT_GT(built, 0u) << name;
  }
}

}  // namespace
}  // namespace bimslam::scenes
