// Load time of the shared real IFC models (../shared/data/ifc), and of JSON and CSV.
// Run from the repository root: build/bench/bimslam_micro_benchmarks
#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>

#include "bimslam/bim/io.h"

namespace {

const char* const kModels[] = {
    "IfcOpenHouse_IFC4.ifc", "AC20-FZK-Haus.ifc",        "duplex.ifc", "ISSUE_171_IfcSurfaceCurveSweptAreaSolid.ifc",
    "example.ifc",           "tested_sample_project.ifc"};

std::string SharedIfc(const char* name) {
  const char* root = std::getenv("BIMSLAM_SHARED_DATA");
  return std::string(root ? root : "../shared/data") + "/ifc/" + name;
}

void BM_LoadIfc(benchmark::State& state) {
  const std::string path = SharedIfc(kModels[state.range(0)]);
  state.SetLabel(kModels[state.range(0)]);
  if (!std::filesystem::exists(path)) {
    state.SkipWithError(("missing " + path).c_str());
    return;
  }
  size_t walls = 0;
  for (auto _ : state) {
    const bimslam::bim::Model model = bimslam::bim::LoadIfc(path);
    walls = model.walls.size();
    benchmark::DoNotOptimize(walls);
  }
  state.counters["walls"] = static_cast<double>(walls);
}
BENCHMARK(BM_LoadIfc)->DenseRange(0, 5)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_JsonRoundTrip(benchmark::State& state) {
  const std::string path = SharedIfc("duplex.ifc");
  if (!std::filesystem::exists(path)) {
    state.SkipWithError(("missing " + path).c_str());
    return;
  }
  const bimslam::bim::Model model = bimslam::bim::LoadIfc(path);
  for (auto _ : state) {
    const std::string text = bimslam::bim::ToJson(model);
    benchmark::DoNotOptimize(bimslam::bim::ParseJson(text, "memory"));
  }
}
BENCHMARK(BM_JsonRoundTrip)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
