#include "bimslam/bench/process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <map>
#include <sstream>
#include <thread>

extern char** environ;

namespace bimslam::bench {
namespace {

bool IsExecutableFile(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(path.c_str(), X_OK) == 0;
}

// This process's environment with `overrides` set, as NAME=value strings.
std::vector<std::string> Environment(const std::vector<std::pair<std::string, std::string>>& overrides) {
  std::map<std::string, std::string> values;
  std::vector<std::string> order;
  for (char** e = environ; e && *e; ++e) {
    const std::string entry(*e);
    const size_t eq = entry.find('=');
    if (eq == std::string::npos) continue;
    const std::string name = entry.substr(0, eq);
    if (!values.count(name)) order.push_back(name);
    values[name] = entry.substr(eq + 1);
  }
  for (const auto& [name, value] : overrides) {
    if (!values.count(name)) order.push_back(name);
    values[name] = value;
  }
  std::vector<std::string> out;
  for (const std::string& name : order) out.push_back(name + "=" + values[name]);
  return out;
}

std::vector<char*> Pointers(std::vector<std::string>& strings) {
  std::vector<char*> out;
  for (std::string& s : strings) out.push_back(s.data());
  out.push_back(nullptr);
  return out;
}

ProcessOutcome NotStarted(const std::string& why) {
  ProcessOutcome o;
  o.kind = ProcessOutcome::Kind::kNotStarted;
  o.error = why;
  return o;
}

}  // namespace

std::optional<std::string> FindExecutable(const std::string& name) {
  if (name.empty()) return std::nullopt;
  if (name.find('/') != std::string::npos) {
    if (IsExecutableFile(name)) return name;
    return std::nullopt;
  }
  const char* path = std::getenv("PATH");
  std::stringstream folders(path ? path : "/usr/local/bin:/usr/bin:/bin");
  for (std::string folder; std::getline(folders, folder, ':');) {
    const std::string candidate = (folder.empty() ? std::string(".") : folder) + "/" + name;
    if (IsExecutableFile(candidate)) return candidate;
  }
  return std::nullopt;
}

ProcessOutcome RunProcess(const ProcessOptions& options) {
  using Clock = std::chrono::steady_clock;
  if (options.argv.empty()) return NotStarted("no program given");
  // Everything the child needs is made before the fork: between fork and exec it calls only
  // async-signal-safe functions (the parent may have other threads).
  std::vector<std::string> argv_strings = options.argv;
  std::vector<std::string> env_strings = Environment(options.environment);
  std::vector<char*> argv = Pointers(argv_strings), envp = Pointers(env_strings);
  const int log = ::open(options.log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (log < 0) return NotStarted("cannot open the log " + options.log_path + ": " + std::strerror(errno));
  const int null_in = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  // exec failures come back through this pipe (closed on a successful exec).
  int report[2];
  if (::pipe2(report, O_CLOEXEC) != 0) {
    ::close(log);
    if (null_in >= 0) ::close(null_in);
    return NotStarted(std::string("pipe: ") + std::strerror(errno));
  }
  const char* dir = options.working_dir.empty() ? nullptr : options.working_dir.c_str();
  const auto started = Clock::now();
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int error = errno;
    ::close(log);
    ::close(report[0]);
    ::close(report[1]);
    if (null_in >= 0) ::close(null_in);
    return NotStarted(std::string("fork: ") + std::strerror(error));
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    int error = 0;
    if (dir && ::chdir(dir) != 0) error = errno;
    if (!error && (::dup2(log, STDOUT_FILENO) < 0 || ::dup2(log, STDERR_FILENO) < 0)) error = errno;
    if (!error && null_in >= 0) ::dup2(null_in, STDIN_FILENO);
    if (!error) {
      ::execve(argv[0], argv.data(), envp.data());
      error = errno;
    }
    const ssize_t written = ::write(report[1], &error, sizeof error);
    (void)written;
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also here: no race with a kill before the child set it
  ::close(report[1]);
  ::close(log);
  if (null_in >= 0) ::close(null_in);
  int child_error = 0;
  ssize_t got;
  do {
    got = ::read(report[0], &child_error, sizeof child_error);
  } while (got < 0 && errno == EINTR);
  ::close(report[0]);

  ProcessOutcome outcome;
  int status = 0;
  bool timed_out = false;
  for (;;) {
    const pid_t done = ::waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (done < 0 && errno != EINTR) {
      outcome.kind = ProcessOutcome::Kind::kNotStarted;
      outcome.error = std::string("waitpid: ") + std::strerror(errno);
      return outcome;
    }
    const double elapsed = std::chrono::duration<double>(Clock::now() - started).count();
    if (options.timeout_s > 0.0 && elapsed > options.timeout_s) {
      ::kill(-pid, SIGKILL);
      while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
      }
      timed_out = true;
      break;
    }
    if (options.stop && options.stop->load()) {
      ::kill(-pid, SIGTERM);
      const auto asked = Clock::now();
      while (::waitpid(pid, &status, WNOHANG) == 0) {
        if (Clock::now() - asked > std::chrono::seconds(5)) {
          ::kill(-pid, SIGKILL);
          while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
          }
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(elapsed < 1.0 ? 2 : 20));
  }
  outcome.seconds = std::chrono::duration<double>(Clock::now() - started).count();
  if (got == static_cast<ssize_t>(sizeof child_error)) {
    outcome.kind = ProcessOutcome::Kind::kNotStarted;
    outcome.error = "cannot run " + options.argv[0] + (dir ? " in " + options.working_dir : std::string()) + ": " +
                    std::strerror(child_error);
  } else if (timed_out) {
    outcome.kind = ProcessOutcome::Kind::kTimedOut;
  } else if (WIFEXITED(status)) {
    outcome.kind = ProcessOutcome::Kind::kExited;
    outcome.exit_code = WEXITSTATUS(status);
  } else {
    outcome.kind = ProcessOutcome::Kind::kSignalled;
    outcome.signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
  }
  return outcome;
}

}  // namespace bimslam::bench
