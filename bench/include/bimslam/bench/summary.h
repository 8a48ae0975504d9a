// The tables of a run folder (`bimslam run`): what summary.md and summary.csv hold, made from the
// runs' RunResults alone.
#pragma once

#include <string>
#include <vector>

#include "bimslam/bench/runner.h"
#include "bimslam/bench/scenario.h"

namespace bimslam::bench {

// summary.md: the ATE overview (one row per scenario, one column per mode, means over runs, the
// best per row in bold, failed runs (tracked < 50 %) as a dash), the sequences (the paper's
// table of them: visible walls, spaces, area, length, duration; simulated scenarios), then per scenario three tables
// with one row per mode: trajectory and map accuracy, walls (detection, map-wall planes,
// matching) and runtime; a value a mode does not have is a dash. summary.csv: one row per run.
// The columns of both are documented in scenarios/README.md.
void WriteSummary(const std::vector<RunResult>& results, const std::string& out_dir);
std::string SummaryMarkdown(const std::vector<RunResult>& results);

// The sequences table of summary.md for these scenarios, with the walls and spaces named.
std::string SequencesMarkdown(const std::vector<Scenario>& scenarios);

}  // namespace bimslam::bench
