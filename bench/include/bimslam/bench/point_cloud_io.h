// Point clouds as PLY files (the map and the reference clouds), readable by Open3D, CloudCompare
// and MeshLab: x, y, z as float32, optionally red, green, blue as uchar. Written atomically (a
// crash or a full disk leaves any earlier file intact).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "bimslam/core/image.h"

namespace bimslam::bench {

enum class PlyEncoding { kBinaryLittleEndian, kAscii };

// colours is empty or one per point (asserted). Throws InputError naming the path when the file
// cannot be written.
void WritePointCloudPly(const std::string& path, const std::vector<Eigen::Vector3d>& points,
                        const std::vector<Rgb8>& colours = {}, PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);

// The PLY file's bytes, as WritePointCloudPly writes them.
std::string PointCloudPly(const std::vector<Eigen::Vector3d>& points, const std::vector<Rgb8>& colours = {},
                          PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);

}  // namespace bimslam::bench
