// The command line's progress report over frames.
#pragma once

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>

namespace bimslam::cli {

// A progress bar on a terminal; a plain line every 10 % otherwise (CI logs).
class ProgressReport {
 public:
  explicit ProgressReport(std::string label)
      : label_(std::move(label)), tty_(isatty(fileno(stderr))), start_(std::chrono::steady_clock::now()) {}
  void operator()(size_t done, size_t total) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const double rate = done / std::max(elapsed, 1e-9);
    const double eta = (total - done) / std::max(rate, 1e-9);
    if (tty_) {
      const int width = 30, filled = static_cast<int>(width * done / std::max<size_t>(total, 1));
      std::fprintf(stderr, "\r%s [%s%s] %zu/%zu frames, %.1f frames/s, ETA %.0f s ", label_.c_str(),
                   std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(), done, total, rate, eta);
      if (done == total) std::fprintf(stderr, "\n");
    } else if (done == total || done * 10 / std::max<size_t>(total, 1) > last_decile_) {
      last_decile_ = done * 10 / std::max<size_t>(total, 1);
      std::fprintf(stderr, "%s: %zu/%zu frames, %.1f frames/s, ETA %.0f s\n", label_.c_str(), done, total, rate, eta);
    }
  }

 private:
  std::string label_;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
  size_t last_decile_ = 0;
};

}  // namespace bimslam::cli
