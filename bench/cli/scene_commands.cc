#include "scene_commands.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>

#include "bimslam/bim/io.h"
#include "bimslam/bim/plan.h"
#include "bimslam/scenes/builder.h"
#include "bimslam/scenes/details.h"
#include "bimslam/scenes/floor_plan.h"
#include "bimslam/scenes/gltf_io.h"
#include "bimslam/sim/building.h"

namespace bimslam::cli {
namespace {

struct SceneArgs {
  std::string preset;
  std::string bim;
  std::string storey;
  std::string stage;
  std::uint64_t seed = 1;
  std::string out;
  std::string plan;
  std::string input;
  bool json = false;
  double area = 0.0;
  int spaces = 0;
  int walls = 0;
};

void RunBuild(const SceneArgs& args) {
  const int sources = !args.preset.empty() + !args.bim.empty() + (args.area > 0.0);
  if (sources != 1) {
    throw InputError("", "give exactly one of --preset, --bim and --area (with --spaces, --walls)", 0,
                     "--preset/--bim/--area");
  }
  scenes::SceneOptions options;
  options.seed = args.seed;
  bim::Model plan;
  std::vector<scenes::Space> spaces;
  const auto start = std::chrono::steady_clock::now();
  if (args.area > 0.0) {
    scenes::FloorPlanOptions plan_options;
    plan_options.area_m2 = args.area;
    plan_options.spaces = args.spaces > 0 ? args.spaces : 4;
    plan_options.walls = args.walls > 0 ? args.walls : 3 * (plan_options.spaces - 1) + 4;
    plan_options.seed = args.seed;
    scenes::FloorPlan floor_plan = scenes::GenerateFloorPlan(plan_options);
    plan = std::move(floor_plan.model);
    spaces = std::move(floor_plan.spaces);
  } else {
    // The same building a scenario with this preset (or BIM) and seed simulates.
    sim::Building building = sim::LoadBuilding(args.preset, args.bim, args.storey, args.seed, "--storey");
    if (!building.storey.empty() && args.storey.empty()) {
      std::fprintf(stderr, "bimslam: building storey '%s' (choose another with --storey)\n", building.storey.c_str());
    }
    plan = std::move(building.plan);
    spaces = std::move(building.spaces);
    options.stage = building.stage;
  }
  if (!args.stage.empty() && !scenes::ParseStage(args.stage, &options.stage)) {
    throw InputError("", "unknown stage '" + args.stage + "' (finished, cs-early, cs-mid, cs-furn)", 0, "--stage");
  }
  const scenes::Scene scene = scenes::BuildScene(plan, spaces, options);
  scenes::SaveGlb(args.out, scene);
  if (!args.plan.empty()) bim::WritePlan(plan, args.plan);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("wrote %s: %zu walls, %zu triangles, stage %s, %.2f s\n", args.out.c_str(), plan.walls.size(),
              scene.TriangleCount(), scenes::ToString(scene.stage), seconds);
}

nlohmann::json Summary(const scenes::Scene& scene) {
  size_t built = 0, missing = 0, partial = 0;
  nlohmann::json deviations = nlohmann::json::array();
  for (const scenes::WallBuild& b : scene.walls) {
    missing += b.state == scenes::WallBuild::State::kMissing;
    partial += b.state == scenes::WallBuild::State::kPartial;
    built += b.state != scenes::WallBuild::State::kMissing;
    if (b.state != scenes::WallBuild::State::kMissing) {
      deviations.push_back({{"bim_id", b.bim_id}, {"offset_m", b.offset_m}, {"angle_rad", b.angle_rad}});
    }
  }
  nlohmann::json materials = nlohmann::json::array();
  for (const scenes::Material& m : scene.materials) {
    materials.push_back({{"name", m.name},
                         {"texel_size_m", m.texel_size_m},
                         {"ir_reflectance", m.ir_reflectance},
                         {"specularity", m.specularity}});
  }
  nlohmann::json details = nlohmann::json::array();
  for (const scenes::DetailCount& d : scenes::CountDetails(scene)) {
    details.push_back({{"kind", d.kind}, {"class", ToString(d.semantic)}, {"count", d.count}});
  }
  return {{"triangles", scene.TriangleCount()},
          {"walls_planned", scene.walls.size()},
          {"walls_built", built},
          {"walls_missing", missing},
          {"walls_partial", partial},
          {"deviations", deviations},
          {"spaces", scene.spaces.size()},
          {"area_m2", scene.FloorArea()},
          {"stage", scenes::ToString(scene.stage)},
          {"lights", scene.lights.size()},
          {"materials", materials},
          {"details", details}};
}

void RunInfo(const SceneArgs& args) {
  const scenes::Scene scene = scenes::LoadGlb(args.input);
  const nlohmann::json s = Summary(scene);
  if (args.json) {
    std::cout << s.dump(2) << "\n";
    return;
  }
  std::printf(
      "scene      %s\nstage      %s\ntriangles  %zu\nwalls      %zu planned, %zu built, "
      "%zu partial, %zu missing\nspaces     %zu, %.1f m2\nlights     %zu\n",
      args.input.c_str(), scenes::ToString(scene.stage), scene.TriangleCount(), s["walls_planned"].get<size_t>(),
      s["walls_built"].get<size_t>(), s["walls_partial"].get<size_t>(), s["walls_missing"].get<size_t>(),
      scene.spaces.size(), scene.FloorArea(), scene.lights.size());
  std::printf("\n%-24s %-11s %9s\n", "detail", "class", "count");
  for (const scenes::DetailCount& d : scenes::CountDetails(scene)) {
    std::printf("%-24s %-11s %9zu\n", d.kind.c_str(), ToString(d.semantic), d.count);
  }
  std::printf("\n%-24s %-11s %9s %9s\n", "wall", "state", "offset m", "angle deg");
  for (const scenes::WallBuild& b : scene.walls) {
    std::printf("%-24s %-11s %9.4f %9.3f%s\n", b.bim_id.c_str(), scenes::ToString(b.state), b.offset_m,
                b.angle_rad * 180.0 / M_PI, b.studs_only ? "  studs only" : "");
  }
}

}  // namespace

void AddSceneCommands(CLI::App& app) {
  auto args = std::make_shared<SceneArgs>();
  CLI::App* scene = app.add_subcommand("scene", "Build and inspect as-built scenes");
  scene->require_subcommand(1);

  CLI::App* build = scene->add_subcommand("build", "Build an as-built scene (glTF binary)");
  build->add_option("--preset", args->preset, "office1, office2, cs1, cs2-mid or cs3-furn");
  build->add_option("--bim", args->bim, "BIM file (.ifc, .csv or .json) to build instead");
  build->add_option("--storey", args->storey, "Storey of --bim to build (id or name)");
  build->add_option("--area", args->area, "Generate a plan of this footprint (m2) instead");
  build->add_option("--spaces", args->spaces, "With --area: rooms + corridor (default 4)");
  build->add_option("--walls", args->walls, "With --area: target wall count");
  build->add_option("--stage", args->stage, "finished, cs-early, cs-mid or cs-furn");
  build->add_option("--seed", args->seed, "Random seed (layout of presets, deviations, clutter)");
  build->add_option("--out", args->out, "Output .glb")->required();
  build->add_option("--plan", args->plan, "Also draw the plan (.png or .svg)");
  build->callback([args] { RunBuild(*args); });

  CLI::App* info = scene->add_subcommand("info", "Summarise a scene");
  info->add_option("file", args->input, "Scene .glb")->required();
  info->add_flag("--json", args->json, "Print the summary as JSON");
  info->callback([args] { RunInfo(*args); });
}

}  // namespace bimslam::cli
