#include "report_heatmap.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>

#include "bimslam/core/input_error.h"

namespace bimslam::bench {
namespace {

constexpr int kCellWidth = 96, kCellHeight = 44, kLeft = 170, kTop = 78, kRight = 24, kBottom = 56;
const cv::Scalar kInk(30, 30, 30), kGrey(200, 200, 200), kWhite(255, 255, 255);

void Text(cv::Mat& image, const std::string& text, cv::Point at, double scale, const cv::Scalar& colour,
          bool centred = false, int thickness = 1) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, thickness, &baseline);
  if (centred) at -= cv::Point(size.width / 2, -size.height / 2);
  cv::putText(image, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, thickness, cv::LINE_AA);
}

std::string Number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f", v);
  return text;
}

}  // namespace

std::string HeatMapPng(const HeatMap& map) {
  const int rows = static_cast<int>(map.rows.size()), columns = static_cast<int>(map.columns.size());
  int baseline = 0;
  const int title_width = cv::getTextSize(map.title, cv::FONT_HERSHEY_SIMPLEX, 0.6, 1, &baseline).width;
  const int width = std::max({kLeft + columns * kCellWidth + kRight, title_width + 24, 520});
  const int height = kTop + rows * kCellHeight + kBottom;
  cv::Mat image(height, width, CV_8UC3, kWhite);
  double low = 0.0, high = 0.0;
  bool any = false;
  for (const auto& row : map.values) {
    for (const auto& v : row) {
      if (!v) continue;
      low = any ? std::min(low, *v) : *v;
      high = any ? std::max(high, *v) : *v;
      any = true;
    }
  }
  // One byte per grid point, coloured through the colour map at once.
  cv::Mat levels(std::max(rows, 1), std::max(columns, 1), CV_8UC1, cv::Scalar(0));
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < columns; ++c) {
      const std::optional<double>& v = map.values[r][c];
      if (!v) continue;
      double t = high > low ? (*v - low) / (high - low) : 0.5;
      if (map.lower_is_better) t = 1.0 - t;  // bright is better
      levels.at<unsigned char>(r, c) = static_cast<unsigned char>(std::clamp(t, 0.0, 1.0) * 255.0 + 0.5);
    }
  }
  cv::Mat colours;
  cv::applyColorMap(levels, colours, cv::COLORMAP_VIRIDIS);
  Text(image, map.title, {12, 26}, 0.6, kInk, false, 1);
  Text(image, map.column_key + " ->", {kLeft, 52}, 0.45, kInk);
  Text(image, map.row_key, {12, kTop - 8}, 0.45, kInk);
  for (int c = 0; c < columns; ++c) {
    Text(image, map.columns[c], {kLeft + c * kCellWidth + kCellWidth / 2, kTop - 12}, 0.45, kInk, true);
  }
  for (int r = 0; r < rows; ++r) {
    const int y = kTop + r * kCellHeight;
    Text(image, map.rows[r], {12, y + kCellHeight / 2 + 5}, 0.45, kInk);
    for (int c = 0; c < columns; ++c) {
      const cv::Rect cell(kLeft + c * kCellWidth, y, kCellWidth - 2, kCellHeight - 2);
      const std::optional<double>& v = map.values[r][c];
      if (!v) {
        cv::rectangle(image, cell, kGrey, cv::FILLED);
        Text(image, "-", (cell.tl() + cell.br()) / 2, 0.5, kInk, true);
        continue;
      }
      const cv::Vec3b colour = colours.at<cv::Vec3b>(r, c);
      cv::rectangle(image, cell, cv::Scalar(colour[0], colour[1], colour[2]), cv::FILLED);
      const double luminance = 0.114 * colour[0] + 0.587 * colour[1] + 0.299 * colour[2];
      Text(image, Number(*v), (cell.tl() + cell.br()) / 2, 0.5, luminance > 128 ? kInk : kWhite, true);
    }
  }
  const std::string scale =
      any ? "colour: " + Number(low) + " to " + Number(high) + " " + map.unit + ", brighter is " + "better"
          : "no values";
  Text(image, scale, {12, height - 20}, 0.45, kInk);
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", image, png)) throw InputError(map.title, "the heat map could not be encoded as PNG");
  return std::string(png.begin(), png.end());
}

}  // namespace bimslam::bench
