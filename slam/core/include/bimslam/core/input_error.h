// The one exception type for bad input at the system's boundaries (files, CLI, YAML).
// It carries where the problem is, so the CLI can print one clear line and exit non-zero.
#pragma once

#include <stdexcept>
#include <string>

namespace bimslam {

class InputError : public std::runtime_error {
 public:
  // line: 1-based, 0 when not applicable; key: the offending field, empty when not applicable.
  InputError(std::string file, std::string problem, int line = 0, std::string key = "");

  const std::string& file() const { return file_; }
  const std::string& problem() const { return problem_; }
  int line() const { return line_; }
  const std::string& key() const { return key_; }

 private:
  std::string file_;
  std::string problem_;
  int line_;
  std::string key_;
};

}  // namespace bimslam
