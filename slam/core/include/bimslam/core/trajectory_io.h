// TUM RGB-D trajectory files: one pose per line, "timestamp tx ty tz qx qy qz qw", the
// timestamp in seconds, '#' comments and blank lines allowed. Inside bimslam time is int64
// nanoseconds; timestamps are parsed from their decimal text exactly (up to 9 decimals), never
// through a double, so that reading and writing round-trips exactly.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "bimslam/core/pose.h"

namespace bimslam {

struct StampedPose {
  std::int64_t t_ns = 0;
  Pose T_w_c;
};

using StampedTrajectory = std::vector<StampedPose>;

// Throws InputError naming the file and line for a malformed line (wrong field count, a field
// that is not a number, a quaternion far from unit norm).
StampedTrajectory ReadTumTrajectory(const std::string& path);
StampedTrajectory ParseTumTrajectory(std::istream& in, const std::string& source_name);

// Writes with 9 decimals (nanosecond timestamps, nanometre translations); atomically.
void WriteTumTrajectory(const std::string& path, const StampedTrajectory& trajectory);
void FormatTumTrajectory(std::ostream& out, const StampedTrajectory& trajectory);

// Decimal seconds text <-> nanoseconds, exact. ParseSecondsToNs returns false on bad text.
bool ParseSecondsToNs(const std::string& text, std::int64_t* t_ns);
std::string FormatNsAsSeconds(std::int64_t t_ns);

}  // namespace bimslam
