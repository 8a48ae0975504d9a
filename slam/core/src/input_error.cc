#include "bimslam/core/input_error.h"

#include <utility>

namespace bimslam {
namespace {

std::string Format(const std::string& file, const std::string& problem, int line, const std::string& key) {
  std::string where = file.empty() ? std::string("<input>") : file;
  if (line > 0) where += ":" + std::to_string(line);
  if (!key.empty()) where += ": key '" + key + "'";
  return where + ": " + problem;
}

}  // namespace

InputError::InputError(std::string file, std::string problem, int line, std::string key)
    : std::runtime_error(Format(file, problem, line, key)),
      file_(std::move(file)),
      problem_(std::move(problem)),
      line_(line),
      key_(std::move(key)) {}

}  // namespace bimslam
