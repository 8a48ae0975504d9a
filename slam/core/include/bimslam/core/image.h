// A minimal owning image: row-major pixels of one type. The SLAM core's frames use it so that
// core/ depends on nothing but Eigen; modules that use OpenCV wrap its data without copying.
#pragma once

#include <cassert>
#include <cstdint>
#include <vector>

namespace bimslam {

template <typename T>
class Image {
 public:
  Image() = default;
  Image(int width, int height, const T& fill = T{})
      : width_(width), height_(height), pixels_(static_cast<size_t>(width) * height, fill) {
    assert(width >= 0 && height >= 0);
  }

  int width() const { return width_; }
  int height() const { return height_; }
  bool empty() const { return pixels_.empty(); }

  T& operator()(int u, int v) { return pixels_[Index(u, v)]; }
  const T& operator()(int u, int v) const { return pixels_[Index(u, v)]; }
  T* data() { return pixels_.data(); }
  const T* data() const { return pixels_.data(); }
  T* row(int v) { return pixels_.data() + static_cast<size_t>(v) * width_; }
  const T* row(int v) const { return pixels_.data() + static_cast<size_t>(v) * width_; }

 private:
  size_t Index(int u, int v) const {
    assert(u >= 0 && u < width_ && v >= 0 && v < height_);
    return static_cast<size_t>(v) * width_ + u;
  }

  int width_ = 0;
  int height_ = 0;
  std::vector<T> pixels_;
};

struct Rgb8 {
  std::uint8_t r = 0;
  std::uint8_t g = 0;
  std::uint8_t b = 0;
};

}  // namespace bimslam
