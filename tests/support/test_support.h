// Helpers shared by the test suites: the shared real data, temporary folders, running the CLI.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <sys/wait.h>

#include "bimslam/core/input_error.h"

namespace bimslam::testing {

// The real recordings and models made by others live beside the checkout, never inside it.
inline std::string SharedData(const std::string& relative) {
  return std::string(BIMSLAM_SOURCE_DIR) + "/../shared/data/" + relative;
}

// Skips the current test with a clear message when a shared file is absent.
#define BIMSLAM_REQUIRE_SHARED(path)                                              \
  do {                                                                            \
    if (!std::filesystem::exists(path)) {                                         \
      GTEST_SKIP() << "shared test data not found: " << (path)                    \
                   << " (tests that need ../shared/data are skipped without it)"; \
    }                                                                             \
  } while (0)

inline std::string SourcePath(const std::string& relative) { return std::string(BIMSLAM_SOURCE_DIR) + "/" + relative; }

inline std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// A fresh folder under the system temp dir, removed with its contents at the end of the test.
class TempDir {
 public:
  TempDir() {
    std::random_device device;
    path_ = std::filesystem::temp_directory_path() /
            ("bimslam-test-" + std::to_string(device()) + "-" + std::to_string(device()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string File(const std::string& name) const { return (path_ / name).string(); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// Expects parse() to throw InputError naming `file`, `line` (0: none) and `key` (empty: none),
// with `words` in its message: the contract of every reader of user input.
template <typename Parse>
void ExpectInputError(const Parse& parse, const std::string& file, int line, const std::string& key,
                      const std::string& words, const std::string& context) {
  try {
    parse();
    ADD_FAILURE() << "no error for: " << context;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), file) << e.what();
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.key(), key) << e.what();
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

struct CommandResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

// Runs a shell command line, capturing stdout and stderr.
inline CommandResult RunCommand(const std::string& command) {
  TempDir dir;
  const std::string out = dir.File("stdout"), err = dir.File("stderr");
  const int status = std::system((command + " >" + out + " 2>" + err + " </dev/null").c_str());
  CommandResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.out = ReadText(out);
  result.err = ReadText(err);
  return result;
}

}  // namespace bimslam::testing
