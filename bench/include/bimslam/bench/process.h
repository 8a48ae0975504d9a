// Running another program, as the benchmark runs an external peer: in a working folder of its
// own, its standard output and error into a log file, stopped when it runs past a timeout.
// POSIX (fork and exec); the program runs in a process group of its own, so a wrapper script's
// children are stopped with it.
#pragma once

#include <atomic>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace bimslam::bench {

struct ProcessOptions {
  // argv[0] is the program's path (FindExecutable); no shell is involved.
  std::vector<std::string> argv;
  std::string working_dir;
  // Set on top of this process's environment.
  std::vector<std::pair<std::string, std::string>> environment;
  // Standard output and error, both, truncated first; standard input is /dev/null.
  std::string log_path;
  double timeout_s = 0.0;  // 0: none
  // When set and it turns true, the process group is stopped (SIGTERM, SIGKILL 5 s later) and
  // the outcome is kSignalled: how a caller interrupted by the user takes its children along.
  const std::atomic<bool>* stop = nullptr;
};

struct ProcessOutcome {
  enum class Kind { kExited, kSignalled, kTimedOut, kNotStarted };
  Kind kind = Kind::kNotStarted;
  int exit_code = 0;     // kExited
  int signal = 0;        // kSignalled
  double seconds = 0.0;  // wall time
  std::string error;     // kNotStarted: why (the log or folder could not be opened, exec failed)
  bool ok() const { return kind == Kind::kExited && exit_code == 0; }
};

// Runs the program to its end, or kills its process group at the timeout.
ProcessOutcome RunProcess(const ProcessOptions& options);

// The file a command's program names: a name with a '/' as it is, a bare name searched in PATH.
// nullopt when there is no such executable file.
std::optional<std::string> FindExecutable(const std::string& name);

}  // namespace bimslam::bench
