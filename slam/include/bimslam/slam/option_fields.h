// The options structs say once what their fields are, and everything that reads, writes,
// compares or documents options walks them through it. Each options struct has
//
//   template <typename V> void VisitFields(V& v) {
//     v("features", features);              // a field: bool, int, std::uint64_t, double or an enum
//     v.Section("dead_reckoning", dead_reckoning);  // a nested options struct
//   }
//
// and a visitor is any type with those two calls (bench/ reads and writes YAML with them; the
// tests compare with them). Fields that are not options (a mode's `enabled`, the BIM's named
// walls) are left out of VisitFields. An enum option names its values through EnumNames.
#pragma once

#include <array>
#include <string>
#include <type_traits>
#include <utility>

namespace bimslam::slam {

// The depth noise the SLAM's tests of planarity and fit assume by default, sigma_z = k z^2 with
// k the sigma of 1/z (1/m): subpixel disparity sigma / (f b), the D435i at 424x240 (0.08 px /
// (212 px x 0.05 m) = 0.00755, rounded); its 848x480 mode halves it. The one definition the
// options' defaults share (the wall detector's inlier band sets its own, tighter k).
inline constexpr double kDepthNoiseAt1m = 0.0075;

// Specialised for each option enum E: `static constexpr std::array<std::pair<E, const char*>, N>
// kValues` in the order a user reads them.
template <typename E>
struct EnumNames;

template <typename E>
const char* ToString(E value) {
  for (const auto& [v, name] : EnumNames<E>::kValues) {
    if (v == value) return name;
  }
  return "?";
}

template <typename E>
bool FromString(const std::string& text, E* value) {
  for (const auto& [v, name] : EnumNames<E>::kValues) {
    if (text == name) {
      *value = v;
      return true;
    }
  }
  return false;
}

// "a, b or c": the names of E's values, for messages and documentation.
template <typename E>
std::string NamesOf() {
  std::string out;
  const auto& values = EnumNames<E>::kValues;
  for (size_t i = 0; i < values.size(); ++i) {
    if (i > 0) out += i + 1 == values.size() ? " or " : ", ";
    out += values[i].second;
  }
  return out;
}

// True for the enums that have EnumNames: a visitor tells them from the numbers by this.
template <typename E, typename = void>
struct IsOptionEnum : std::false_type {};
template <typename E>
struct IsOptionEnum<E, std::void_t<decltype(EnumNames<E>::kValues)>> : std::true_type {};

}  // namespace bimslam::slam
