// The options structs' Validate() helper: one problem line "field must be rule (is value)".
#pragma once

#include <sstream>
#include <string>
#include <vector>

namespace bimslam::slam {

template <typename T>
void Require(bool ok, const char* field, const char* rule, T value, std::vector<std::string>* problems) {
  if (ok) return;
  std::ostringstream s;
  s << field << " must be " << rule << " (is " << value << ")";
  problems->push_back(s.str());
}

}  // namespace bimslam::slam
