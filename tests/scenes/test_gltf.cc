#include "bimslam/scenes/gltf_io.h"

#include <gtest/gtest.h>

#include "bimslam/bim/io.h"
#include "bimslam/core/input_error.h"
#include "bimslam/scenes/builder.h"
#include "bimslam/scenes/floor_plan.h"
#include "support/test_support.h"

namespace bimslam::scenes {
namespace {

using bimslam::testing::ReadText;
using bimslam::testing::TempDir;
using bimslam::testing::WriteText;

Scene Sample() {
  const FloorPlan plan = GenerateFloorPlan(FindPreset("cs2-mid").plan);
  SceneOptions options;
  options.stage = Stage::kCsMid;
  options.seed = 123456789012345ull;
  options.not_built = {"W04"};
  return BuildScene(plan.model, plan.spaces, options);
}

TEST(Gltf, RoundTripPreservesGeometryMaterialsAndLabels) {
  TempDir dir;
  const Scene scene = Sample();
  SaveGlb(dir.File("s.glb"), scene);
  const Scene back = LoadGlb(dir.File("s.glb"));
  EXPECT_EQ(back.stage, scene.stage);
  EXPECT_EQ(back.seed, scene.seed);
  EXPECT_EQ(bim::ToJson(back.plan), bim::ToJson(scene.plan));
  ASSERT_EQ(back.materials.size(), scene.materials.size());
  for (size_t i = 0; i < scene.materials.size(); ++i) {
    const Material &a = scene.materials[i], &b = back.materials[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.texel_size_m, b.texel_size_m);
    EXPECT_EQ(a.ir_reflectance, b.ir_reflectance);
    EXPECT_EQ(a.specularity, b.specularity);
    ASSERT_EQ(a.textures.size(), b.textures.size()) << a.name;
    for (size_t k = 0; k < a.textures.size(); ++k) {
      const Image<Rgb8>&ta = a.textures[k], &tb = b.textures[k];
      ASSERT_EQ(ta.width(), tb.width());
      ASSERT_EQ(ta.height(), tb.height());
      EXPECT_EQ(0, std::memcmp(ta.data(), tb.data(), 3 * ta.width() * ta.height())) << a.name << " " << k;
    }
  }
  ASSERT_EQ(back.meshes.size(), scene.meshes.size());
  for (size_t i = 0; i < scene.meshes.size(); ++i) {
    const Mesh &a = scene.meshes[i], &b = back.meshes[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.material, b.material);
    EXPECT_TRUE(a.label == b.label) << a.name;
    EXPECT_EQ(a.positions, b.positions);
    EXPECT_EQ(a.normals, b.normals);
    EXPECT_EQ(a.uvs, b.uvs);
    EXPECT_EQ(a.triangles, b.triangles);
  }
  ASSERT_EQ(back.lights.size(), scene.lights.size());
  for (size_t i = 0; i < scene.lights.size(); ++i) {
    EXPECT_EQ(back.lights[i].kind, scene.lights[i].kind);
    EXPECT_EQ(back.lights[i].position, scene.lights[i].position);
    EXPECT_EQ(back.lights[i].direction, scene.lights[i].direction);
    EXPECT_EQ(back.lights[i].intensity, scene.lights[i].intensity);
  }
  ASSERT_EQ(back.walls.size(), scene.walls.size());
  for (size_t i = 0; i < scene.walls.size(); ++i) {
    EXPECT_EQ(back.walls[i].bim_id, scene.walls[i].bim_id);
    EXPECT_EQ(back.walls[i].state, scene.walls[i].state);
    EXPECT_EQ(back.walls[i].offset_m, scene.walls[i].offset_m);
    EXPECT_EQ(back.walls[i].angle_rad, scene.walls[i].angle_rad);
    EXPECT_EQ(back.walls[i].studs_only, scene.walls[i].studs_only);
  }
  ASSERT_EQ(back.spaces.size(), scene.spaces.size());
  EXPECT_EQ(back.spaces[0].max, scene.spaces[0].max);
  // Writing what was read gives the same file.
  EXPECT_EQ(ToGlb(back), ReadText(dir.File("s.glb")));
}

TEST(Gltf, SceneOfABimWithoutSpacesRoundTrips) {
  TempDir dir;
  const bim::Model plan = bim::LoadJson(bimslam::testing::SourcePath("scenarios/bim/demo-site.json"));
  SceneOptions options;
  options.stage = Stage::kCsEarly;
  const Scene scene = BuildScene(plan, {}, options);
  ASSERT_TRUE(scene.spaces.empty());
  SaveGlb(dir.File("s.glb"), scene);
  const Scene back = LoadGlb(dir.File("s.glb"));
  EXPECT_TRUE(back.spaces.empty());
  EXPECT_EQ(back.meshes.size(), scene.meshes.size());
  EXPECT_EQ(ToGlb(back), ReadText(dir.File("s.glb")));
}

TEST(Gltf, IsValidGlbContainer) {
  const std::string glb = ToGlb(Sample());
  ASSERT_GT(glb.size(), 20u);
  EXPECT_EQ(glb.substr(0, 4), "glTF");
  std::uint32_t version, length;
  std::memcpy(&version, glb.data() + 4, 4);
  std::memcpy(&length, glb.data() + 8, 4);
  EXPECT_EQ(version, 2u);
  EXPECT_EQ(length, glb.size());
  EXPECT_NE(glb.find("KHR_lights_punctual"), std::string::npos);
  EXPECT_NE(glb.find("\"bim_wall\""), std::string::npos);
}

TEST(Gltf, CorruptOrForeignFilesAreErrors) {
  TempDir dir;
  const std::string glb = ToGlb(Sample());
  WriteText(dir.File("cut.glb"), glb.substr(0, glb.size() / 3));
  EXPECT_THROW(LoadGlb(dir.File("cut.glb")), InputError);
  WriteText(dir.File("text.glb"), "hello");
  EXPECT_THROW(LoadGlb(dir.File("text.glb")), InputError);
  EXPECT_THROW(LoadGlb(dir.File("absent.glb")), InputError);
  // A material's textures must be a power of two of one square size (the repeat cells' hash
  // selects among them): three, or one of another size, is a corrupt scene naming the material.
  Scene three = Sample();
  three.materials[0].textures.resize(3);
  SaveGlb(dir.File("three.glb"), three);
  bimslam::testing::ExpectInputError([&] { LoadGlb(dir.File("three.glb")); }, dir.File("three.glb"), 0, "",
                                     "3 textures, not a power of two", "three textures");
  Scene mixed = Sample();
  mixed.materials[0].textures.resize(1);
  mixed.materials[0].textures.push_back(Image<Rgb8>(4, 4));
  SaveGlb(dir.File("mixed.glb"), mixed);
  bimslam::testing::ExpectInputError([&] { LoadGlb(dir.File("mixed.glb")); }, dir.File("mixed.glb"), 0, "",
                                     "not all square and of one size", "textures of two sizes");
}

}  // namespace
}  // namespace bimslam::scenes
