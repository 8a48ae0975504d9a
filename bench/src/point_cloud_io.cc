#include "bimslam/bench/point_cloud_io.h"

#include <cassert>
#include <cstdint>
#include <cstring>
#include <sstream>

#include "bimslam/core/atomic_file.h"

namespace bimslam::bench {
namespace {

// PLY's binary_little_endian needs little-endian floats; write them byte by byte so the file is
// right on any host.
void AppendFloat(std::string* out, float value) {
  std::uint32_t bits;
  std::memcpy(&bits, &value, sizeof(bits));
  for (int k = 0; k < 4; ++k) out->push_back(static_cast<char>((bits >> (8 * k)) & 0xffu));
}

}  // namespace

std::string PointCloudPly(const std::vector<Eigen::Vector3d>& points, const std::vector<Rgb8>& colours,
                          PlyEncoding encoding) {
  assert(colours.empty() || colours.size() == points.size());
  const bool coloured = !colours.empty();
  std::ostringstream header;
  header << "ply\nformat " << (encoding == PlyEncoding::kAscii ? "ascii" : "binary_little_endian")
         << " 1.0\ncomment bimslam point cloud, metres\nelement vertex " << points.size()
         << "\nproperty float x\nproperty float y\nproperty float z\n";
  if (coloured) header << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  header << "end_header\n";
  std::string out = header.str();
  if (encoding == PlyEncoding::kAscii) {
    std::ostringstream body;
    body.precision(9);  // float32 round-trips with 9 significant digits
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3f p = points[i].cast<float>();
      body << p.x() << ' ' << p.y() << ' ' << p.z();
      if (coloured) body << ' ' << int{colours[i].r} << ' ' << int{colours[i].g} << ' ' << int{colours[i].b};
      body << '\n';
    }
    return out + body.str();
  }
  out.reserve(out.size() + points.size() * (coloured ? 15 : 12));
  for (size_t i = 0; i < points.size(); ++i) {
    for (int k = 0; k < 3; ++k) AppendFloat(&out, static_cast<float>(points[i][k]));
    if (coloured) {
      out.push_back(static_cast<char>(colours[i].r));
      out.push_back(static_cast<char>(colours[i].g));
      out.push_back(static_cast<char>(colours[i].b));
    }
  }
  return out;
}

void WritePointCloudPly(const std::string& path, const std::vector<Eigen::Vector3d>& points,
                        const std::vector<Rgb8>& colours, PlyEncoding encoding) {
  WriteFileAtomically(path, PointCloudPly(points, colours, encoding));
}

}  // namespace bimslam::bench
