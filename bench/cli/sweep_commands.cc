#include "sweep_commands.h"

#include <sched.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <thread>

#include "bimslam/bench/process.h"
#include "bimslam/bench/report.h"
#include "bimslam/bench/sweep.h"
#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"
#include "progress.h"

namespace bimslam::cli {
namespace {

namespace fs = std::filesystem;

int Cores() {
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
  return std::max(1u, std::thread::hardware_concurrency());
}

std::string SelfExecutable() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw InputError("/proc/self/exe", "cannot find the bimslam executable: " + ec.message());
  return self.string();
}

std::string ReadLog(const std::string& path) {
  try {
    std::string text = ReadFileBytes(path);
    while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
    return text;
  } catch (const InputError&) {
    return "";
  }
}

// A progress line over cells, with an ETA from the cells finished so far.
class CellProgressLine {
 public:
  explicit CellProgressLine(size_t total)
      : total_(total), tty_(isatty(fileno(stderr))), start_(std::chrono::steady_clock::now()) {}
  void Update(size_t done, size_t failed) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const double eta = done ? elapsed / done * (total_ - done) : 0.0;
    const int width = 30, filled = static_cast<int>(width * done / std::max<size_t>(total_, 1));
    char eta_text[48];
    if (done == 0) {
      std::snprintf(eta_text, sizeof eta_text, "ETA -");
    } else {
      std::snprintf(eta_text, sizeof eta_text, "ETA %.0f min %02.0f s", std::floor(eta / 60.0), std::fmod(eta, 60.0));
    }
    std::fprintf(stderr, "%ssweep [%s%s] %zu/%zu cells, %zu failed, %.0f s, %s%s", tty_ ? "\r" : "",
                 std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(), done, total_, failed,
                 elapsed, eta_text, tty_ && done < total_ ? " " : "\n");
    std::fflush(stderr);
  }

 private:
  size_t total_;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
};

struct SweepArgs {
  std::string spec, out, executor = "local";
  int jobs = 1, threads = 0;
  std::vector<std::string> slurm_options;
  bool dry_run = false, wait = false;
  double poll_s = 5.0;
};

// Set by SIGINT and SIGTERM during a local sweep: the running cells are stopped with it (each
// cell is a process group of its own, which a terminal's Ctrl-C does not reach), so that a
// re-run never finds a cell still at work.
std::atomic<bool> interrupted{false};

extern "C" void OnInterrupt(int) { interrupted.store(true); }

int RunLocal(const SweepArgs& args, const bench::SweepMatrix& matrix, const bench::SweepLayout& layout,
             const std::vector<size_t>& todo) {
  struct sigaction action {};
  action.sa_handler = OnInterrupt;
  sigemptyset(&action.sa_mask);
  ::sigaction(SIGINT, &action, nullptr);
  ::sigaction(SIGTERM, &action, nullptr);
  const int cores = Cores();
  const int threads = args.threads > 0 ? args.threads : std::max(1, cores / args.jobs);
  if (args.jobs * threads > cores) {
    std::fprintf(stderr, "sweep: warning: %d cells x %d threads is more than the %d cores here\n", args.jobs, threads,
                 cores);
  }
  const std::string self = SelfExecutable();
  std::fprintf(stderr, "sweep: %d cells at a time, %d threads each\n", args.jobs, threads);
  CellProgressLine progress(todo.size());
  progress.Update(0, 0);
  size_t done = 0, failed = 0;
  const std::vector<bench::LocalCellReport> reports = bench::RunLocalSweep(
      matrix, layout, todo, args.jobs,
      [&](const bench::SweepCell& cell) {
        return std::vector<std::string>{
            self,        "sweep-cell",           layout.Matrix(), "--index", std::to_string(cell.index),
            "--threads", std::to_string(threads)};
      },
      [&](const bench::LocalCellReport& r) {
        ++done;
        failed += r.ok ? 0 : 1;
        progress.Update(done, failed);
      },
      &interrupted);
  if (interrupted.load()) {
    std::printf(
        "sweep: interrupted: the running cells were stopped (their partial folders are not results); "
        "run the same command again to go on\n");
    return 130;
  }
  size_t bad = 0;
  for (const bench::LocalCellReport& r : reports) {
    if (r.ok) continue;
    ++bad;
    std::printf("failed: cell %zu %s: %s; log %s\n", r.index, matrix.cells[r.index].id.c_str(), r.problem.c_str(),
                r.log.c_str());
  }
  std::printf("sweep: %zu cells ran, %zu failed; results in %s/cells\n", reports.size() - bad, bad, layout.dir.c_str());
  if (bad) std::printf("sweep: run the same command again to retry the failed cells\n");
  return bad ? 1 : 0;
}

struct ProcessText {
  bool ok = false;
  std::string text;
};

ProcessText Capture(const std::vector<std::string>& argv, const bench::SweepLayout& layout, const std::string& name) {
  bench::ProcessOptions options;
  const std::optional<std::string> program = bench::FindExecutable(argv.front());
  if (!program) return {false, argv.front() + ": not found in PATH"};
  options.argv = argv;
  options.argv.front() = *program;
  options.log_path = (fs::path(layout.LogDir()) / name).string();
  options.timeout_s = 120.0;
  const bench::ProcessOutcome outcome = bench::RunProcess(options);
  return {outcome.ok(),
          outcome.kind == bench::ProcessOutcome::Kind::kNotStarted ? outcome.error : ReadLog(options.log_path)};
}

bool IsTerminalState(const std::string& state) {
  static const std::set<std::string> terminal = {"COMPLETED", "FAILED",    "CANCELLED", "TIMEOUT",      "NODE_FAIL",
                                                 "PREEMPTED", "BOOT_FAIL", "DEADLINE",  "OUT_OF_MEMORY"};
  return terminal.count(state.substr(0, state.find(' '))) > 0;
}

// Polls squeue until no task of the job is pending or running; false when squeue keeps failing.
bool WaitForJob(const std::string& job, const bench::SweepMatrix& matrix, const bench::SweepLayout& layout,
                const std::vector<size_t>& indices, double poll_s) {
  std::string last;
  int failures = 0;
  for (;;) {
    const ProcessText q = Capture({"squeue", "-h", "-r", "-j", job, "-o", "%i %T"}, layout, "squeue.log");
    if (!q.ok) {
      // Once the controller has forgotten the job, squeue calls its id invalid: it is over.
      if (q.text.find("Invalid job id") != std::string::npos) return true;
      if (++failures >= 10) {
        std::fprintf(stderr, "sweep: squeue keeps failing: %s\n", q.text.c_str());
        return false;
      }
    } else {
      failures = 0;
      std::map<std::string, int> states;
      std::istringstream lines(q.text);
      for (std::string line; std::getline(lines, line);) {
        const size_t space = line.find(' ');
        if (space == std::string::npos) continue;
        const std::string state = line.substr(space + 1);
        if (!IsTerminalState(state)) ++states[state];
      }
      size_t done = 0;
      for (size_t i : indices) done += layout.Done(matrix.cells[i]) ? 1 : 0;
      std::string now =
          "sweep: job " + job + ": " + std::to_string(done) + "/" + std::to_string(indices.size()) + " cells finished";
      for (const auto& [state, n] : states) now += ", " + std::to_string(n) + " " + state;
      if (now != last) std::fprintf(stderr, "%s\n", now.c_str());
      last = now;
      if (states.empty()) return true;
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(poll_s));
  }
}

int RunSlurm(const SweepArgs& args, const bench::SweepMatrix& matrix, const bench::SweepLayout& layout,
             const std::vector<size_t>& todo) {
  bench::SlurmOptions options;
  options.sbatch_options = args.slurm_options;
  options.cpus_per_task = args.threads > 0 ? args.threads : 1;
  const std::string script = (fs::path(layout.dir) / "sweep.sbatch").string();
  WriteFileAtomically(script, bench::SbatchScript(layout, SelfExecutable(), todo, options));
  fs::permissions(script, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  if (args.dry_run) {
    std::printf("sweep: wrote %s (--array=%s); submit it with: sbatch %s\n", script.c_str(),
                bench::ArraySpec(todo).c_str(), script.c_str());
    return 0;
  }
  if (!bench::FindExecutable("sbatch")) {
    throw InputError("sbatch", "not found in PATH: the Slurm executor needs Slurm's client commands (slurm-client)");
  }
  const ProcessText submitted = Capture({"sbatch", "--parsable", script}, layout, "sbatch.log");
  if (!submitted.ok) throw InputError(script, "sbatch refused the job array: " + submitted.text);
  const std::optional<std::string> job = bench::ParseSbatchJobId(submitted.text);
  if (!job) throw InputError(script, "sbatch printed no job id: " + submitted.text);
  WriteFileAtomically((fs::path(layout.dir) / "slurm-job.txt").string(), *job + "\n");
  std::printf("sweep: submitted Slurm job %s: %zu array tasks (--array=%s)\n", job->c_str(), todo.size(),
              bench::ArraySpec(todo).c_str());
  std::printf("%s\n", job->c_str());
  std::fflush(stdout);
  if (!args.wait) return 0;
  if (!WaitForJob(*job, matrix, layout, todo, args.poll_s)) return 1;
  size_t bad = 0;
  std::map<std::string, std::string> sacct_states;
  for (size_t i : todo) {
    const bench::SweepCell& cell = matrix.cells[i];
    if (layout.Done(cell)) continue;
    if (!bad) {
      // With accounting, sacct says how each task ended; without it, the folders say enough.
      const ProcessText acct =
          Capture({"sacct", "-n", "-P", "-X", "-j", *job, "-o", "JobID,State,ExitCode"}, layout, "sacct.log");
      std::istringstream lines(acct.ok ? acct.text : "");
      for (std::string line; std::getline(lines, line);) {
        const size_t bar = line.find('|');
        if (bar != std::string::npos) sacct_states[line.substr(0, bar)] = line.substr(bar + 1);
      }
    }
    ++bad;
    const std::string log = (fs::path(layout.LogDir()) / ("slurm-" + *job + "_" + std::to_string(i) + ".log")).string();
    const std::string task = *job + "_" + std::to_string(i);
    std::string why = sacct_states.count(task) ? " (" + sacct_states[task] + ")" : "";
    const std::string record = ReadLog(layout.FailureRecord(cell));
    std::printf("failed: task %s cell %s%s: no result; log %s%s\n", task.c_str(), cell.id.c_str(), why.c_str(),
                log.c_str(), record.empty() ? "" : ("; failure record " + layout.FailureRecord(cell)).c_str());
  }
  std::printf("sweep: job %s finished: %zu cells ran, %zu failed\n", job->c_str(), todo.size() - bad, bad);
  if (bad) std::printf("sweep: run the same command again to submit the failed cells again\n");
  return bad ? 1 : 0;
}

void Sweep(const SweepArgs& args) {
  // The spec is read and every cell's scenario checked before anything is written or submitted.
  const bench::SweepSpec spec = bench::LoadSweepSpec(args.spec);
  const bench::SweepMatrix matrix = bench::ExpandSweep(spec);
  const bench::SweepLayout layout{fs::absolute(args.out).lexically_normal().string()};
  bench::WriteMatrix(matrix, layout);
  const std::vector<size_t> todo = bench::UnfinishedCells(matrix, layout);
  std::printf("sweep: %zu cells, %zu finished, %zu to run; matrix %s\n", matrix.cells.size(),
              matrix.cells.size() - todo.size(), todo.size(), layout.Matrix().c_str());
  std::fflush(stdout);
  int status = 0;
  if (todo.empty()) {
    std::printf("sweep: nothing to run; tabulate with: bimslam report %s\n", layout.dir.c_str());
  } else if (args.executor == "slurm") {
    status = RunSlurm(args, matrix, layout, todo);
  } else if (args.dry_run) {
    for (size_t i : todo) std::printf("cell %zu %s\n", i, matrix.cells[i].id.c_str());
  } else {
    status = RunLocal(args, matrix, layout, todo);
  }
  if (status != 0) throw CLI::RuntimeError(status);
}

struct CellArgs {
  std::string matrix;
  size_t index = 0;
  int threads = 0;
};

void SweepCell(const CellArgs& args) {
  const bench::SweepMatrix matrix = bench::LoadMatrix(args.matrix);
  const bench::SweepLayout layout{fs::absolute(args.matrix).parent_path().lexically_normal().string()};
  int threads = args.threads;
  if (threads <= 0) {
    const char* slurm = std::getenv("SLURM_CPUS_PER_TASK");
    threads = slurm ? std::max(1, std::atoi(slurm)) : 1;
  }
  if (args.index >= matrix.cells.size()) {
    throw InputError(
        args.matrix,
        "no cell " + std::to_string(args.index) + ": the matrix has " + std::to_string(matrix.cells.size()), 0,
        "--index");
  }
  const bench::SweepCell& cell = matrix.cells[args.index];
  std::printf("cell %zu %s: %s, mode %s, seed %d", cell.index, cell.id.c_str(), cell.scenario.c_str(),
              cell.mode.c_str(), cell.seed);
  for (const std::string& o : cell.overrides) std::printf(" --set %s", o.c_str());
  std::printf("\n");
  std::fflush(stdout);
  ProgressReport progress(cell.id);
  const auto started = std::chrono::steady_clock::now();
  const bench::CellOutcome outcome = bench::RunSweepCell(matrix, args.index, layout, threads, std::ref(progress));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  if (outcome == bench::CellOutcome::kSkipped) {
    std::printf("cell %zu %s: already finished, skipped\n", cell.index, cell.id.c_str());
  } else {
    std::printf("cell %zu %s: finished in %.1f s: %s\n", cell.index, cell.id.c_str(), seconds,
                layout.CellDir(cell).c_str());
  }
}

struct ReportArgs {
  std::string dir, out;
};

void Report(const ReportArgs& args) {
  const std::string out = args.out.empty() ? (fs::path(args.dir) / "report").string() : args.out;
  const std::vector<std::string> files = bench::WriteReport(args.dir, out);
  std::printf("report: %zu files in %s; start at %s\n", files.size(), out.c_str(),
              (fs::path(out) / "report.md").string().c_str());
}

}  // namespace

void AddSweepCommands(CLI::App& app) {
  auto sweep_args = std::make_shared<SweepArgs>();
  CLI::App* sweep = app.add_subcommand(
      "sweep",
      "Run a sweep spec (scenarios x modes x seeds x a grid of --set overrides) cell by cell, resumably, "
      "on this machine or as a Slurm job array (spec and folders: scenarios/README.md, \"Sweeps\")");
  sweep->add_option("spec", sweep_args->spec, "Sweep spec YAML")->required();
  sweep->add_option("--out", sweep_args->out, "Sweep folder: matrix.json, cells/<id>/, logs/")->required();
  sweep->add_option("--jobs,-j", sweep_args->jobs, "Local executor: cells at a time (default 1)")
      ->check(CLI::PositiveNumber);
  sweep
      ->add_option("--threads", sweep_args->threads,
                   "Rendering threads per cell (default: cores / jobs locally, 1 per Slurm task; "
                   "on Slurm also --cpus-per-task)")
      ->check(CLI::NonNegativeNumber);
  sweep->add_option("--executor", sweep_args->executor, "local (default) or slurm")
      ->check(CLI::IsMember({"local", "slurm"}));
  sweep->add_option("--slurm-opt", sweep_args->slurm_options,
                    "An extra sbatch option for the job array, as --slurm-opt=--partition=debug (repeatable)");
  sweep->add_flag("--dry-run", sweep_args->dry_run,
                  "Write matrix.json (and for Slurm the sbatch script) and list the cells to run; run nothing");
  sweep->add_flag("--wait", sweep_args->wait, "Slurm: wait for the job array to end and report the failed tasks");
  sweep->add_option("--poll", sweep_args->poll_s, "Slurm --wait: seconds between squeue polls (default 5)")
      ->check(CLI::PositiveNumber);
  sweep->callback([sweep_args] { Sweep(*sweep_args); });

  auto cell_args = std::make_shared<CellArgs>();
  CLI::App* cell = app.add_subcommand(
      "sweep-cell",
      "Run one cell of a sweep's matrix.json (what each Slurm array task runs); a finished cell is skipped");
  cell->add_option("matrix", cell_args->matrix, "The sweep's matrix.json")->required();
  cell->add_option("--index", cell_args->index, "The cell's index (e.g. $SLURM_ARRAY_TASK_ID)")->required();
  cell->add_option("--threads", cell_args->threads, "Rendering threads (default $SLURM_CPUS_PER_TASK, else 1)")
      ->check(CLI::NonNegativeNumber);
  cell->callback([cell_args] { SweepCell(*cell_args); });

  auto report_args = std::make_shared<ReportArgs>();
  CLI::App* report = app.add_subcommand(
      "report",
      "Tabulate a sweep folder or any folder of run outputs over seeds: per-cell statistics, the paper's "
      "tables, heat maps over swept keys; CSV, JSON, PNG and report.md");
  report->add_option("dir", report_args->dir, "A sweep folder (with matrix.json) or a folder of run outputs")
      ->required();
  report->add_option("--out", report_args->out, "Report folder (default DIR/report)");
  report->callback([report_args] { Report(*report_args); });
}

}  // namespace bimslam::cli
