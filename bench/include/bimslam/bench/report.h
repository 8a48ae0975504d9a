// `bimslam report`: a sweep folder (or any folder of run outputs) as tables over seeds: per cell
// mean, std and 95 % interval with the failures counted, the paper's tables (ATE per sequence
// and mode with Diff % against walls, map RMSE, matching precision, robustness to the prior) and
// heat maps over two swept keys. Every aggregate is CSV and JSON; report.md links them. The
// output depends on the runs' scores only (no dates, hosts, timings or absolute paths), so two
// executions of one sweep give byte-identical reports.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace bimslam::bench {

// A configuration: the values of the swept keys (YAML text), sorted by key.
using ReportConfig = std::vector<std::pair<std::string, std::string>>;

struct ReportRun {
  std::string scenario, mode;
  int seed = 0;
  ReportConfig config;
  bool failed = false;                   // tracked on less than half its frames (metrics.json `failed`)
  std::map<std::string, double> values;  // by metric name (ReportMetricNames); absent when null
};

// A cell a sweep's matrix lists without a result (never run, killed, or failed).
struct ReportMissing {
  std::string scenario, mode;
  int seed = 0;
  ReportConfig config;
  std::string why;
};

struct ReportInputs {
  std::vector<ReportRun> runs;
  std::vector<ReportMissing> missing;
  std::vector<std::string> notes;  // what report.md says about its inputs
};

// The metrics aggregated, as named in the CSV and JSON files.
const std::vector<std::string>& ReportMetricNames();

// Mean, sample standard deviation and the half-width of the 95 % interval of the mean
// (Student's t with n-1 degrees of freedom) of values over seeds; std and interval need two.
struct SeedSummary {
  size_t n = 0;
  std::optional<double> mean, std, ci95;
};
SeedSummary SummariseSeeds(const std::vector<double>& values);

struct ReportCell {
  std::string scenario, mode;
  ReportConfig config;
  std::vector<int> seeds;
  size_t failed_runs = 0;  // tracked < 50 %
  size_t missing = 0;      // matrix cells without a result
  // ATE, RPE and map RMSE leave out failed runs and are empty when most runs failed (the
  // paper's dashes); the others are over every run.
  std::map<std::string, SeedSummary> metrics;
  std::optional<long> correct, matched;  // matching counts summed over the runs
};
std::vector<ReportCell> AggregateRuns(const ReportInputs& inputs);

// The runs under `dir`: with a matrix.json, the matrix's cells (those without results become
// ReportMissing); otherwise every metrics.json below, the configuration from a cell.json beside
// or above it (a sweep cell's grid, or ci/suite's --set list).
ReportInputs CollectReportInputs(const std::string& dir);

// The report's files by name (report.md, *.csv, *.json, *.png).
std::map<std::string, std::string> MakeReport(const ReportInputs& inputs);

// MakeReport of CollectReportInputs(dir), written into out_dir (each file atomically); returns
// the files' names.
std::vector<std::string> WriteReport(const std::string& dir, const std::string& out_dir);

}  // namespace bimslam::bench
