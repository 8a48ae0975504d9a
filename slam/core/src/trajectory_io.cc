#include "bimslam/core/trajectory_io.h"

#include <cctype>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <istream>
#include <ostream>
#include <sstream>

#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"

namespace bimslam {
namespace {

// A quaternion whose norm is further than this from 1 is a malformed line, not rounding.
constexpr double kQuaternionNormTolerance = 1e-3;

bool ParseDouble(const std::string& text, double* value) {
  const char* begin = text.c_str();
  char* end = nullptr;
  *value = std::strtod(begin, &end);
  return end != begin && *end == '\0' && std::isfinite(*value);
}

}  // namespace

bool ParseSecondsToNs(const std::string& text, std::int64_t* t_ns) {
  size_t i = 0;
  bool negative = false;
  if (i < text.size() && (text[i] == '-' || text[i] == '+')) negative = text[i++] == '-';
  std::int64_t seconds = 0;
  size_t integer_digits = 0;
  while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) {
    if (seconds > (INT64_MAX / 1000000000 - 9) / 10) return false;  // overflow
    seconds = seconds * 10 + (text[i++] - '0');
    ++integer_digits;
  }
  std::int64_t fraction = 0;
  size_t fraction_digits = 0;
  bool round_up = false;
  if (i < text.size() && text[i] == '.') {
    ++i;
    while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) {
      if (fraction_digits < 9) {
        fraction = fraction * 10 + (text[i] - '0');
      } else if (fraction_digits == 9) {
        round_up = text[i] >= '5';  // nearest nanosecond, halves away from zero
      }
      ++fraction_digits;
      ++i;
    }
  }
  if (i != text.size() || integer_digits + fraction_digits == 0) return false;
  for (size_t k = std::min<size_t>(fraction_digits, 9); k < 9; ++k) fraction *= 10;
  std::int64_t ns = seconds * 1000000000 + fraction + (round_up ? 1 : 0);
  *t_ns = negative ? -ns : ns;
  return true;
}

std::string FormatNsAsSeconds(std::int64_t t_ns) {
  const bool negative = t_ns < 0;
  const std::uint64_t magnitude =
      negative ? static_cast<std::uint64_t>(-(t_ns + 1)) + 1 : static_cast<std::uint64_t>(t_ns);
  char buffer[40];
  std::snprintf(buffer, sizeof(buffer), "%s%" PRIu64 ".%09" PRIu64, negative ? "-" : "", magnitude / 1000000000u,
                magnitude % 1000000000u);
  return buffer;
}

StampedTrajectory ParseTumTrajectory(std::istream& in, const std::string& source_name) {
  StampedTrajectory trajectory;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    std::istringstream fields(line);
    std::vector<std::string> tokens;
    for (std::string token; fields >> token;) tokens.push_back(token);
    if (tokens.empty()) continue;
    if (tokens.size() != 8) {
      throw InputError(source_name,
                       "expected 8 fields 'timestamp tx ty tz qx qy qz qw', found " + std::to_string(tokens.size()),
                       line_number);
    }
    StampedPose sample;
    if (!ParseSecondsToNs(tokens[0], &sample.t_ns)) {
      throw InputError(source_name, "timestamp '" + tokens[0] + "' is not a number", line_number);
    }
    double v[7];
    for (int k = 0; k < 7; ++k) {
      if (!ParseDouble(tokens[k + 1], &v[k])) {
        throw InputError(source_name,
                         "field " + std::to_string(k + 2) + " '" + tokens[k + 1] + "' is not a finite number",
                         line_number);
      }
    }
    const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
    if (std::abs(q.norm() - 1.0) > kQuaternionNormTolerance) {
      throw InputError(source_name,
                       "quaternion norm " + std::to_string(q.norm()) + " is not 1 (expected order qx qy qz qw)",
                       line_number);
    }
    sample.T_w_c = Pose(q, Eigen::Vector3d(v[0], v[1], v[2]));
    trajectory.push_back(sample);
  }
  if (in.bad()) throw InputError(source_name, "reading failed");
  return trajectory;
}

StampedTrajectory ReadTumTrajectory(const std::string& path) {
  std::istringstream in(ReadFileBytes(path));
  return ParseTumTrajectory(in, path);
}

void FormatTumTrajectory(std::ostream& out, const StampedTrajectory& trajectory) {
  char buffer[256];
  for (const StampedPose& sample : trajectory) {
    const Eigen::Vector3d& t = sample.T_w_c.translation();
    const Eigen::Quaterniond& q = sample.T_w_c.quaternion();
    std::snprintf(buffer, sizeof(buffer), " %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", t.x(), t.y(), t.z(), q.x(), q.y(),
                  q.z(), q.w());
    out << FormatNsAsSeconds(sample.t_ns) << buffer;
  }
}

void WriteTumTrajectory(const std::string& path, const StampedTrajectory& trajectory) {
  WriteFileAtomically(path, [&](std::ostream& out) {
    out << "# timestamp tx ty tz qx qy qz qw\n";
    FormatTumTrajectory(out, trajectory);
  });
}

}  // namespace bimslam
