// Options' Validate() problems joined into one message for an exception.
#pragma once

#include <string>
#include <vector>

namespace bimslam::slam {

inline std::string JoinProblems(const std::vector<std::string>& problems) {
  std::string s;
  for (const auto& p : problems) s += (s.empty() ? "" : "; ") + p;
  return s;
}

}  // namespace bimslam::slam
