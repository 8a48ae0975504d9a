#include "eval_commands.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>
#include <memory>

#include "bimslam/bench/eval.h"
#include "bimslam/core/input_error.h"
#include "bimslam/core/trajectory_io.h"

namespace bimslam::cli {
namespace {

struct EvalArgs {
  std::string reference, estimate, align = "se3";
  double max_difference = 0.01;
  bool json = false;
};

nlohmann::json ToJson(const bench::ErrorStats& s) {
  return {{"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median}, {"std", s.std},
          {"min", s.min},   {"max", s.max},   {"count", s.count}};
}

void Run(const EvalArgs& args) {
  if (args.align != "se3" && args.align != "none") {
    throw InputError("", "must be se3 or none, not '" + args.align + "'", 0, "--align");
  }
  const StampedTrajectory reference = ReadTumTrajectory(args.reference);
  const StampedTrajectory estimate = ReadTumTrajectory(args.estimate);
  const bench::AteResult ate = bench::ComputeAte(
      reference, estimate, args.align == "se3" ? bench::Alignment::kSe3 : bench::Alignment::kNone, args.max_difference);
  std::optional<bench::ErrorStats> rpe_m, rpe_s;
  try {
    rpe_m = bench::ComputeRpe(reference, estimate, 1.0, bench::RpeUnit::kMetres, args.max_difference);
  } catch (const InputError&) {
  }  // shorter than a metre: no RPE per metre
  try {
    rpe_s = bench::ComputeRpe(reference, estimate, 1.0, bench::RpeUnit::kSeconds, args.max_difference);
  } catch (const InputError&) {
  }
  if (args.json) {
    nlohmann::json out = {{"reference", args.reference},
                          {"estimate", args.estimate},
                          {"align", args.align},
                          {"ate_m", ToJson(ate.stats)}};
    if (rpe_m) out["rpe_m_per_m"] = ToJson(*rpe_m);
    if (rpe_s) out["rpe_m_per_s"] = ToJson(*rpe_s);
    std::cout << out.dump(2) << "\n";
    return;
  }
  std::printf("APE w.r.t. translation part (m), %s alignment, %zu matched poses\n",
              args.align == "se3" ? "SE(3) Umeyama" : "no", ate.stats.count);
  std::printf(
      "       max\t%.6f\n      mean\t%.6f\n    median\t%.6f\n       min\t%.6f\n      rmse\t%.6f\n       std\t%.6f\n",
      ate.stats.max, ate.stats.mean, ate.stats.median, ate.stats.min, ate.stats.rmse, ate.stats.std);
  if (rpe_m)
    std::printf("RPE translation per metre travelled: rmse %.6f m/m over %zu pairs\n", rpe_m->rmse, rpe_m->count);
  if (rpe_s) std::printf("RPE translation per second: rmse %.6f m/s over %zu pairs\n", rpe_s->rmse, rpe_s->count);
}

}  // namespace

void AddEvalCommand(CLI::App& app) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* eval =
      app.add_subcommand("eval", "ATE and RPE of an estimated trajectory (TUM files), as evo computes them");
  eval->add_option("reference", args->reference, "Ground-truth trajectory (TUM format)")->required();
  eval->add_option("estimate", args->estimate, "Estimated trajectory (TUM format)")->required();
  eval->add_option("--align", args->align, "se3 (Umeyama, like evo -a) or none");
  eval->add_option("--max-diff", args->max_difference, "Largest timestamp difference when associating, s");
  eval->add_flag("--json", args->json, "Print the results as JSON");
  eval->callback([args] { Run(*args); });
}

}  // namespace bimslam::cli
