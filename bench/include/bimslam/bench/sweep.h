// Parameter sweeps: a spec (scenarios x modes x seeds x a grid of scenario overrides) expands to
// a run matrix of cells with stable ids; each cell is one `bimslam run` of one scenario, mode and
// seed with its overrides, written into its own folder atomically, so that a sweep resumes where
// it stopped. The executors (local pool, Slurm job array) only decide where cells run.
// Spec schema and folder layout: scenarios/README.md, "Sweeps".
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace bimslam::bench {

// One swept or fixed override: a scenario key and its value as YAML text ("0.7", "[0.2, 5]"),
// with the spec line it came from (for errors).
struct SweepValue {
  std::string key, value;
  int line = 0;
  std::string Assignment() const { return key + "=" + value; }
};

struct SweepAxis {
  std::string key;
  int line = 0;
  std::vector<SweepValue> values;
};

struct SweepSpec {
  std::string source;  // the spec file
  struct ScenarioRef {
    std::string path;  // resolved against the spec's folder
    int line = 0;
  };
  std::vector<ScenarioRef> scenarios;
  std::vector<std::string> modes;
  int modes_line = 0;
  std::vector<int> seeds = {1};
  std::vector<SweepValue> set;  // fixed overrides, in spec order
  std::vector<SweepAxis> grid;  // cartesian product, in spec order (the last axis varies fastest)
};

// Strict: unknown keys, an empty list or grid, a wrong-typed value and a key in both set and
// grid are InputErrors naming the spec, the line and the key. Paths are relative to the spec.
SweepSpec ParseSweepSpec(const std::string& text, const std::string& source);
SweepSpec LoadSweepSpec(const std::string& path);

struct SweepCell {
  size_t index = 0;
  std::string id;             // stable: the same scenario, mode, seed and overrides give the same id
  std::string scenario;       // the scenario file (absolute)
  std::string scenario_name;  // its `name`
  std::string mode;
  int seed = 1;  // suite seed S >= 1: run index S-1, the sensor-noise seed scenario seed + S-1
  std::vector<std::pair<std::string, std::string>> grid;  // this cell's grid values, in axis order
  std::vector<std::string> overrides;                     // set, then grid, as "key=value" (what --set takes)
  int run_index() const { return seed - 1; }
};

struct SweepMatrix {
  std::string spec;               // the spec file (absolute)
  std::vector<std::string> keys;  // the grid's keys, in axis order
  std::vector<std::string> set;   // the fixed overrides
  std::vector<SweepCell> cells;
};

// The cells in order scenario, grid point, mode, seed. Every scenario is loaded with every
// grid point's overrides first, so that a key the scenario schema does not know, or a value of
// the wrong type, fails here naming the spec's line, before anything runs or is submitted.
SweepMatrix ExpandSweep(const SweepSpec& spec);

// The id of a cell: "<scenario>-<mode>-seed<S>-<8 hex digits>", the digits a hash of the
// scenario name, mode, seed and the sorted overrides; characters other than [A-Za-z0-9._-] in
// the name and mode become '_'.
std::string SweepCellId(const std::string& scenario_name, const std::string& mode, int seed,
                        const std::vector<std::string>& overrides);

// matrix.json and back (source: the file, for errors).
std::string MatrixJson(const SweepMatrix& matrix);
SweepMatrix ParseMatrixJson(const std::string& text, const std::string& source);
SweepMatrix LoadMatrix(const std::string& path);

// A sweep folder's layout: matrix.json, cells/<id>/ (finished cells: the run's outputs and
// cell.json), cells/.partial/<id>/ (a cell being written), failed/<id>.json (the last failure of
// a cell without results), logs/ (the executors' logs).
struct SweepLayout {
  std::string dir;
  std::string Matrix() const;
  std::string CellDir(const SweepCell& cell) const;
  std::string PartialDir(const SweepCell& cell) const;
  std::string FailureRecord(const SweepCell& cell) const;
  std::string LogDir() const;
  // Finished: its folder holds cell.json (written last, before the folder is renamed into place).
  bool Done(const SweepCell& cell) const;
};

// The cells not yet finished, by index.
std::vector<size_t> UnfinishedCells(const SweepMatrix& matrix, const SweepLayout& layout);

// Writes matrix.json into the sweep folder (creating it), replacing an earlier one: finished
// cells are found by id, so a changed spec reuses the cells it shares with the earlier one.
void WriteMatrix(const SweepMatrix& matrix, const SweepLayout& layout);

enum class CellOutcome { kRan, kSkipped };
// Runs one cell as `bimslam run` does (RunScenario) into cells/.partial/<id>/, adds cell.json,
// then renames the folder to cells/<id>/; a finished cell is skipped. A failure (InputError or
// any exception) is recorded in failed/<id>.json and thrown again; a killed cell leaves only
// its partial folder, which the next attempt removes. A cell still running here (its partial
// folder names a live process on this host) is an InputError: two attempts never share a folder.
using CellProgress = std::function<void(size_t, size_t)>;
CellOutcome RunSweepCell(const SweepMatrix& matrix, size_t index, const SweepLayout& layout, int threads,
                         const CellProgress& progress = {});

// The local executor: `jobs` cells at a time, each a child process (argv_of(cell) gives its
// command line, normally `bimslam sweep-cell MATRIX --index K --threads T`), its output in
// logs/<id>.log. done(cell, ok, seconds) is called as each finishes (from a worker thread, one
// at a time). Returns the indices of the cells that failed.
struct LocalCellReport {
  size_t index = 0;
  bool ok = false;
  double seconds = 0.0;
  std::string log;
  std::string problem;  // when not ok: the exit status or signal
};
// With `stop` set and turning true, the running cells are stopped and no more are started.
std::vector<LocalCellReport> RunLocalSweep(const SweepMatrix& matrix, const SweepLayout& layout,
                                           const std::vector<size_t>& cells, int jobs,
                                           const std::function<std::vector<std::string>(const SweepCell&)>& argv_of,
                                           const std::function<void(const LocalCellReport&)>& done = {},
                                           const std::atomic<bool>* stop = nullptr);

// The Slurm executor's parts.
struct SlurmOptions {
  std::vector<std::string> sbatch_options;  // extra #SBATCH lines, e.g. "--partition=debug"
  int cpus_per_task = 1;
  std::string job_name = "bimslam-sweep";
};
// "0-3" for 0,1,2,3; "1,3,5" or "0-2,7" otherwise (ranges where indices are consecutive).
std::string ArraySpec(const std::vector<size_t>& indices);
// The sbatch script: one array task per unfinished cell, each `bimslam sweep-cell`.
std::string SbatchScript(const SweepLayout& layout, const std::string& bimslam, const std::vector<size_t>& indices,
                         const SlurmOptions& options);
// The job id in `sbatch --parsable` output ("1234" or "1234;cluster"); nullopt when there is none.
std::optional<std::string> ParseSbatchJobId(const std::string& output);

}  // namespace bimslam::bench
