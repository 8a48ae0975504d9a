#include "bim_commands.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>

#include "bimslam/bim/io.h"
#include "bimslam/bim/perturb.h"
#include "bimslam/bim/plan.h"

namespace bimslam::cli {
namespace {

struct BimArgs {
  std::string input;
  std::string output;
  std::string storey;
  bool json = false;
  double omit = 0.0;
  std::string deviate;
  std::uint64_t seed = 0;
};

// The walls of one storey, named by id or name; all walls when `storey` is empty.
bim::Model SelectStorey(const bim::Model& model, const std::string& storey) {
  if (storey.empty()) return model;
  if (const auto id = model.ResolveStorey(storey)) return model.OnlyStorey(*id);
  std::string names;
  for (const bim::Storey& s : model.storeys) {
    names += (names.empty() ? "" : ", ") + (s.name.empty() ? s.id : s.name);
  }
  throw InputError(model.source, "no storey '" + storey + "' (storeys: " + (names.empty() ? "none" : names) + ")", 0,
                   "--storey");
}

std::string StoreyLabel(const bim::Model& model, const std::string& id) {
  const bim::Storey* s = model.FindStorey(id);
  return s && !s->name.empty() ? s->name : id;
}

void PrintInfo(const bim::Model& model) {
  std::printf("source   %s\nschema   %s\nunits    %s (model in metres)\n", model.source.c_str(), model.schema.c_str(),
              model.units.c_str());
  std::printf("walls    %zu loaded, %zu skipped\nstoreys  %zu\n", model.walls.size(), model.skipped.size(),
              model.storeys.size());
  for (const bim::Storey& s : model.storeys) {
    std::printf("  %-24s %-22s elevation %.3f m\n", s.name.c_str(), s.id.c_str(), s.elevation);
  }
  if (!model.walls.empty()) {
    const Eigen::AlignedBox3d box = model.BoundingBox();
    std::printf("bounds   x [%.3f, %.3f]  y [%.3f, %.3f]  z [%.3f, %.3f] m\n", box.min().x(), box.max().x(),
                box.min().y(), box.max().y(), box.min().z(), box.max().z());
  }
  std::printf("\n%-24s %8s %9s %7s %15s %26s %4s  %s\n", "id", "length", "thickness", "height", "normal (x, y)",
              "centroid (x, y, z)", "open", "storey");
  for (const bim::Wall& w : model.walls) {
    const Eigen::Vector3d c = w.centroid();
    std::printf("%-24s %8.3f %9.3f %7.3f  (%6.3f, %6.3f)  (%7.3f, %7.3f, %6.3f) %4zu  %s\n", w.id.c_str(), w.length(),
                w.thickness, w.height, w.normal.x() + 0.0, w.normal.y() + 0.0, c.x() + 0.0, c.y() + 0.0, c.z() + 0.0,
                w.openings.size(), StoreyLabel(model, w.storey).c_str());
  }
  if (!model.skipped.empty()) {
    std::printf("\nskipped\n");
    for (const bim::SkippedElement& s : model.skipped) {
      std::printf("  %-24s %-20s %s\n", s.id.c_str(), s.type.c_str(), s.reason.c_str());
    }
  }
}

void RunInfo(const BimArgs& args) {
  const bim::Model model = SelectStorey(bim::LoadModel(args.input), args.storey);
  if (args.json) {
    std::cout << bim::ToJson(model);
  } else {
    PrintInfo(model);
  }
}

void WriteModel(const bim::Model& model, const std::string& path) {
  const std::string extension = std::filesystem::path(path).extension().string();
  if (extension == ".json") {
    bim::SaveJson(path, model);
  } else if (extension == ".csv") {
    bim::SaveCsv(path, model);
  } else {
    throw InputError(path, "output must be .json or .csv");
  }
}

void RunConvert(const BimArgs& args) {
  const bim::Model model = SelectStorey(bim::LoadModel(args.input), args.storey);
  WriteModel(model, args.output);
  std::printf("wrote %s: %zu walls\n", args.output.c_str(), model.walls.size());
}

void RunPlan(const BimArgs& args) {
  const bim::Model model = SelectStorey(bim::LoadModel(args.input), args.storey);
  bim::WritePlan(model, args.output);
  std::printf("wrote %s: plan of %zu walls\n", args.output.c_str(), model.walls.size());
}

bim::DeviationLevel ParseDeviation(const std::string& text) {
  if (text == "moderate") return bim::kModerateDeviation;
  if (text == "severe") return bim::kSevereDeviation;
  double offset = 0.0, angle_deg = 0.0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%lf,%lf%c", &offset, &angle_deg, &tail) != 2 || !(offset >= 0.0) ||
      !(angle_deg >= 0.0) || !std::isfinite(offset) || !std::isfinite(angle_deg)) {
    throw InputError("", "'" + text + "' is not moderate, severe or D_M,ANGLE_DEG (both >= 0)", 0, "--deviate");
  }
  return {offset, angle_deg * M_PI / 180.0};
}

void RunPerturb(const BimArgs& args) {
  const std::optional<bim::DeviationLevel> deviation =
      args.deviate.empty() ? std::nullopt : std::optional(ParseDeviation(args.deviate));
  bim::Model model = SelectStorey(bim::LoadModel(args.input), args.storey);
  // Omission and deviation draw from separate streams, so adding one keeps the other's result.
  model = bim::Omit(model, args.omit, args.seed);
  if (deviation) {
    model = bim::Deviate(model, deviation->max_offset_m, deviation->max_angle_rad, args.seed ^ 0x9e3779b97f4a7c15ull);
  }
  WriteModel(model, args.output);
  size_t omitted = 0;
  for (const auto& p : model.perturbation) omitted += p.omitted;
  std::printf("wrote %s: %zu walls kept, %zu omitted%s\n", args.output.c_str(), model.walls.size(), omitted,
              deviation ? ", all deviated" : "");
}

}  // namespace

void AddBimCommands(CLI::App& app) {
  auto args = std::make_shared<BimArgs>();
  CLI::App* bim = app.add_subcommand("bim", "Inspect, convert, draw and perturb BIM models");
  bim->require_subcommand(1);

  CLI::App* info = bim->add_subcommand("info", "Walls, storeys and skipped elements of a BIM");
  info->add_option("file", args->input, "BIM file (.ifc, .csv or .json)")->required();
  info->add_flag("--json", args->json, "Print the model as bimslam JSON");
  info->add_option("--storey", args->storey, "Only this storey (id or name)");
  info->callback([args] { RunInfo(*args); });

  CLI::App* convert = bim->add_subcommand("convert", "Convert a BIM to bimslam JSON (or CSV)");
  convert->add_option("in", args->input, "BIM file (.ifc, .csv or .json)")->required();
  convert->add_option("out", args->output, "Output .json (or .csv)")->required();
  convert->add_option("--storey", args->storey, "Only this storey (id or name)");
  convert->callback([args] { RunConvert(*args); });

  CLI::App* plan = bim->add_subcommand("plan", "Draw the top-down plan with wall ids");
  plan->add_option("file", args->input, "BIM file (.ifc, .csv or .json)")->required();
  plan->add_option("--out", args->output, "Output .png or .svg")->required();
  plan->add_option("--storey", args->storey, "Only this storey (id or name)");
  plan->callback([args] { RunPlan(*args); });

  CLI::App* perturb = bim->add_subcommand("perturb", "Omit and/or move walls (a perturbed prior)");
  perturb->add_option("in", args->input, "BIM file (.ifc, .csv or .json)")->required();
  perturb->add_option("out", args->output, "Output .json (or .csv)")->required();
  perturb->add_option("--omit", args->omit, "Fraction of walls to remove")->check(CLI::Range(0.0, 1.0));
  perturb->add_option("--deviate", args->deviate, "moderate (0.2 m, 5 deg), severe (0.8 m, 15 deg) or D_M,ANGLE_DEG");
  perturb->add_option("--seed", args->seed, "Random seed")->required();
  perturb->add_option("--storey", args->storey, "Only this storey (id or name)");
  perturb->callback([args] { RunPerturb(*args); });
}

}  // namespace bimslam::cli
