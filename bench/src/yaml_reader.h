// What the bench's YAML readers (scenarios, peer files) share: every error names the file, the
// line and the key, as InputError prints them. Internal to bench/src.
#pragma once

#include <yaml-cpp/yaml.h>

#include <initializer_list>
#include <set>
#include <string>
#include <utility>

#include "bimslam/core/input_error.h"

namespace bimslam::bench {

// 1-based line of a node in its file; 0 where the node has none (an override, a default).
inline int YamlLineOf(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

class YamlReader {
 public:
  explicit YamlReader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(const YAML::Node& node, const std::string& key, const std::string& what) const {
    throw InputError(source_, what, YamlLineOf(node), key);
  }

  // The mapping's keys must be among `allowed`; an unknown one fails naming the known ones.
  void Keys(const YAML::Node& map, const std::string& path, std::initializer_list<const char*> allowed) const {
    if (!map.IsMap()) Fail(map, path, "must be a mapping");
    const std::set<std::string> keys(allowed.begin(), allowed.end());
    std::string known;
    for (const char* k : allowed) known += (known.empty() ? "" : ", ") + std::string(k);
    for (const auto& item : map) {
      const std::string key = item.first.as<std::string>();
      if (!keys.count(key)) Fail(item.first, path.empty() ? key : path + "." + key, "unknown key (" + known + ")");
    }
  }

  // A scalar as T; anything else fails with "must be <what>".
  template <typename T>
  T Get(const YAML::Node& node, const std::string& key, const char* what) const {
    if (!node.IsScalar()) Fail(node, key, std::string("must be ") + what);
    try {
      return node.as<T>();
    } catch (const YAML::Exception&) {
      Fail(node, key, std::string("must be ") + what);
    }
  }

  const std::string& source() const { return source_; }

 private:
  std::string source_;
};

}  // namespace bimslam::bench
