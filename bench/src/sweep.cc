#include "bimslam/bench/sweep.h"

#include <signal.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "bimslam/bench/external_peer.h"
#include "bimslam/bench/peers.h"
#include "bimslam/bench/process.h"
#include "bimslam/bench/runner.h"
#include "bimslam/bench/scenario.h"
#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"
#include "yaml_reader.h"

namespace bimslam::bench {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A value as the --set text that gives it back: scalars as written, lists and mappings in
// YAML's flow style.
std::string YamlText(const YAML::Node& node) {
  if (node.IsScalar()) return node.Scalar();
  YAML::Emitter out;
  out << YAML::Flow << node;
  return out.c_str();
}

std::vector<std::string> StringList(const YamlReader& r, const YAML::Node& node, const std::string& key,
                                    const char* what) {
  if (!node.IsSequence()) r.Fail(node, key, std::string("must be a list of ") + what);
  if (node.size() == 0) r.Fail(node, key, "must not be empty");
  std::vector<std::string> out;
  for (const auto& item : node) out.push_back(r.Get<std::string>(item, key, what));
  return out;
}

void CheckKey(const YamlReader& r, const YAML::Node& node, const std::string& section, const std::string& key) {
  const bool ok = !key.empty() && key.front() != '.' && key.back() != '.' && key.find("..") == std::string::npos &&
                  key.find('=') == std::string::npos;
  if (!ok) r.Fail(node, section + "." + key, "must be a dotted scenario key such as slam.bim.alpha");
}

std::string Hex32(std::uint64_t hash) {
  char text[9];
  std::snprintf(text, sizeof text, "%08x", static_cast<unsigned>(hash & 0xffffffffu));
  return text;
}

std::string Sanitised(const std::string& text) {
  std::string out = text;
  for (char& c : out) {
    const bool ok =
        (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-';
    if (!ok) c = '_';
  }
  return out;
}

std::vector<SweepSpec::ScenarioRef> ReadScenarios(const YamlReader& r, const YAML::Node& node, const fs::path& folder) {
  const std::vector<std::string> paths = StringList(r, node, "scenarios", "scenario files");
  std::vector<SweepSpec::ScenarioRef> out;
  for (size_t i = 0; i < paths.size(); ++i) {
    fs::path p(paths[i]);
    if (p.is_relative()) p = folder / p;
    out.push_back({fs::absolute(p).lexically_normal().string(), YamlLineOf(node[i])});
  }
  return out;
}

std::vector<int> ReadSeeds(const YamlReader& r, const YAML::Node& node) {
  if (!node.IsSequence()) r.Fail(node, "seeds", "must be a list of seeds >= 1");
  if (node.size() == 0) r.Fail(node, "seeds", "must not be empty");
  std::vector<int> seeds;
  for (const auto& s : node) {
    const int seed = r.Get<int>(s, "seeds", "an integer >= 1");
    if (seed < 1) r.Fail(s, "seeds", "must be >= 1 (seed S is run index S-1)");
    if (std::find(seeds.begin(), seeds.end(), seed) != seeds.end()) {
      r.Fail(s, "seeds", "names seed " + std::to_string(seed) + " twice");
    }
    seeds.push_back(seed);
  }
  return seeds;
}

std::vector<SweepValue> ReadSet(const YamlReader& r, const YAML::Node& node) {
  if (!node.IsMap()) r.Fail(node, "set", "must be a mapping of scenario keys to values");
  std::vector<SweepValue> set;
  for (const auto& item : node) {
    const std::string key = r.Get<std::string>(item.first, "set", "a scenario key");
    CheckKey(r, item.first, "set", key);
    if (!item.second.IsDefined() || item.second.IsNull()) r.Fail(item.first, "set." + key, "needs a value");
    set.push_back({key, YamlText(item.second), YamlLineOf(item.first)});
  }
  return set;
}

std::vector<SweepAxis> ReadGrid(const YamlReader& r, const YAML::Node& node, const std::vector<SweepValue>& set) {
  if (!node.IsMap()) r.Fail(node, "grid", "must be a mapping of scenario keys to lists of values");
  if (node.size() == 0) r.Fail(node, "grid", "is empty: give each swept key a list of values, or leave grid out");
  std::vector<SweepAxis> grid;
  for (const auto& item : node) {
    const std::string key = r.Get<std::string>(item.first, "grid", "a scenario key");
    CheckKey(r, item.first, "grid", key);
    if (!item.second.IsSequence()) r.Fail(item.second, "grid." + key, "must be a list of values");
    if (item.second.size() == 0) r.Fail(item.second, "grid." + key, "is empty: give at least one value");
    SweepAxis axis{key, YamlLineOf(item.first), {}};
    std::set<std::string> seen;
    for (const auto& v : item.second) {
      if (!v.IsDefined() || v.IsNull()) r.Fail(v, "grid." + key, "a value is empty");
      const std::string value = YamlText(v);
      if (!seen.insert(value).second) r.Fail(v, "grid." + key, "names the value " + value + " twice");
      axis.values.push_back({key, value, YamlLineOf(v)});
    }
    for (const SweepValue& fixed : set) {
      if (fixed.key == key) r.Fail(item.first, "grid." + key, "is also in set: a key is either fixed or swept");
    }
    grid.push_back(axis);
  }
  return grid;
}

// Which of the spec's values a scenario error is about: the one whose key is the error's key,
// lies below it or above it (the longest such key); nullptr when none is.
const SweepValue* ValueOfError(const InputError& e, const std::vector<const SweepValue*>& values) {
  const SweepValue* best = nullptr;
  for (const SweepValue* v : values) {
    const bool related =
        e.key() == v->key || e.key().rfind(v->key + ".", 0) == 0 || v->key.rfind(e.key() + ".", 0) == 0;
    if (related && (!best || v->key.size() > best->key.size())) best = v;
  }
  return best;
}

// A mode `bimslam run` would take; an external peer must be installed.
void CheckMode(const SweepSpec& spec, const std::string& mode) {
  const std::vector<std::string> modes = ModeNames(), peers = PeerNames();
  if (std::find(modes.begin(), modes.end(), mode) != modes.end() ||
      std::find(peers.begin(), peers.end(), mode) != peers.end()) {
    return;
  }
  if (mode.rfind("external:", 0) != 0) {
    std::string names;
    for (const auto& list : {modes, peers}) {
      for (const std::string& n : list) names += (names.empty() ? "" : ", ") + n;
    }
    throw InputError(spec.source, "unknown mode '" + mode + "' (" + names + ", external:NAME)", spec.modes_line,
                     "modes");
  }
  try {
    MakeExternalPeer(mode);
  } catch (const InputError& e) {
    throw InputError(spec.source, "mode " + mode + ": " + e.what(), spec.modes_line, "modes");
  }
}

// The grid's points (one value of each axis), the last axis fastest; one empty point without a grid.
std::vector<std::vector<const SweepValue*>> GridPointsOf(const SweepSpec& spec) {
  std::vector<std::vector<const SweepValue*>> points(1);
  for (const SweepAxis& axis : spec.grid) {
    std::vector<std::vector<const SweepValue*>> next;
    for (const auto& point : points) {
      for (const SweepValue& v : axis.values) {
        next.push_back(point);
        next.back().push_back(&v);
      }
    }
    points = std::move(next);
  }
  return points;
}

// The scenario's name, read with the overrides: a scenario error about one of the spec's values
// names that value's line in the spec; any other names the scenario's line.
std::string ScenarioNameWith(const SweepSpec& spec, const SweepSpec::ScenarioRef& ref,
                             const std::vector<const SweepValue*>& values, const std::vector<std::string>& overrides) {
  try {
    return LoadScenario(ref.path, overrides).name;
  } catch (const InputError& e) {
    const SweepValue* culprit = ValueOfError(e, values);
    if (!culprit) throw InputError(spec.source, "scenario " + ref.path + ": " + e.what(), ref.line, "scenarios");
    throw InputError(spec.source,
                     culprit->key + ": " + culprit->value + ": " + e.problem() + " (in scenario " +
                         fs::path(ref.path).filename().string() + ")",
                     culprit->line, culprit->key);
  }
}

// The process a partial folder's running.json names, when it is alive on this host.
std::optional<int> RunningPid(const fs::path& running, const std::string& host) {
  if (!fs::is_regular_file(running)) return std::nullopt;
  try {
    const json j = json::parse(ReadFileBytes(running.string()));
    const int pid = j.at("pid").get<int>();
    if (j.at("host").get<std::string>() != host || pid <= 1 || pid == ::getpid()) return std::nullopt;
    if (::kill(pid, 0) != 0) return std::nullopt;
    // A live process of that number: the cell's only if it is a bimslam sweep-cell (numbers are reused).
    const std::string command = ReadFileBytes("/proc/" + std::to_string(pid) + "/cmdline");
    if (command.find("sweep-cell") == std::string::npos) return std::nullopt;
    return pid;
  } catch (const std::exception&) {
    return std::nullopt;  // half-written or unreadable: a killed attempt's
  }
}

}  // namespace

SweepSpec ParseSweepSpec(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(source, "not valid YAML: " + e.msg, e.mark.line >= 0 ? e.mark.line + 1 : 0);
  }
  const YamlReader r(source);
  if (!root.IsMap()) throw InputError(source, "a sweep spec must be a mapping (scenarios, modes, seeds, set, grid)");
  r.Keys(root, "", {"scenarios", "modes", "seeds", "set", "grid"});
  SweepSpec spec;
  spec.source = source;
  if (!root["scenarios"]) throw InputError(source, "missing: the scenario files to sweep", 0, "scenarios");
  spec.scenarios = ReadScenarios(r, root["scenarios"], fs::path(source).parent_path());
  if (!root["modes"]) throw InputError(source, "missing: the modes to run (orb, walls, bim, ...)", 0, "modes");
  spec.modes = StringList(r, root["modes"], "modes", "mode names");
  spec.modes_line = YamlLineOf(root["modes"]);
  const std::set<std::string> unique_modes(spec.modes.begin(), spec.modes.end());
  if (unique_modes.size() != spec.modes.size()) r.Fail(root["modes"], "modes", "names a mode twice");
  if (root["seeds"]) spec.seeds = ReadSeeds(r, root["seeds"]);
  if (root["set"]) spec.set = ReadSet(r, root["set"]);
  if (root["grid"]) spec.grid = ReadGrid(r, root["grid"], spec.set);
  return spec;
}

SweepSpec LoadSweepSpec(const std::string& path) { return ParseSweepSpec(ReadFileBytes(path), path); }

std::string SweepCellId(const std::string& scenario_name, const std::string& mode, int seed,
                        const std::vector<std::string>& overrides) {
  std::vector<std::string> sorted = overrides;
  std::sort(sorted.begin(), sorted.end());
  std::string canonical = "scenario=" + scenario_name + "\nmode=" + mode + "\nseed=" + std::to_string(seed) + "\n";
  for (const std::string& o : sorted) canonical += "set " + o + "\n";
  std::uint64_t hash = 1469598103934665603ull;  // FNV-1a, 64 bit
  for (const unsigned char c : canonical) {
    hash ^= c;
    hash *= 1099511628211ull;
  }
  return Sanitised(scenario_name) + "-" + Sanitised(mode) + "-seed" + std::to_string(seed) + "-" +
         Hex32(hash ^ (hash >> 32));
}

SweepMatrix ExpandSweep(const SweepSpec& spec) {
  for (const std::string& mode : spec.modes) CheckMode(spec, mode);
  const std::vector<std::vector<const SweepValue*>> points = GridPointsOf(spec);
  SweepMatrix matrix;
  matrix.spec = fs::absolute(spec.source).lexically_normal().string();
  for (const SweepAxis& axis : spec.grid) matrix.keys.push_back(axis.key);
  for (const SweepValue& v : spec.set) matrix.set.push_back(v.Assignment());
  std::map<std::string, std::string> file_of_name;
  std::set<std::string> ids;
  for (const SweepSpec::ScenarioRef& ref : spec.scenarios) {
    if (!fs::is_regular_file(ref.path)) {
      throw InputError(spec.source, "no scenario file " + ref.path, ref.line, "scenarios");
    }
    for (const auto& point : points) {
      std::vector<const SweepValue*> values;
      for (const SweepValue& v : spec.set) values.push_back(&v);
      values.insert(values.end(), point.begin(), point.end());
      std::vector<std::string> overrides;
      for (const SweepValue* v : values) overrides.push_back(v->Assignment());
      const std::string name = ScenarioNameWith(spec, ref, values, overrides);
      if (file_of_name.count(name) && file_of_name[name] != ref.path) {
        throw InputError(spec.source,
                         "scenarios " + file_of_name[name] + " and " + ref.path + " share the name '" + name +
                             "': cells and tables are named by it",
                         ref.line, "scenarios");
      }
      file_of_name[name] = ref.path;
      for (const std::string& mode : spec.modes) {
        for (const int seed : spec.seeds) {
          SweepCell cell;
          cell.index = matrix.cells.size();
          cell.scenario = ref.path;
          cell.scenario_name = name;
          cell.mode = mode;
          cell.seed = seed;
          for (const SweepValue* v : point) cell.grid.emplace_back(v->key, v->value);
          cell.overrides = overrides;
          cell.id = SweepCellId(name, mode, seed, overrides);
          if (!ids.insert(cell.id).second) {
            throw InputError(spec.source, "two cells would share the id " + cell.id + " (a scenario listed twice?)",
                             ref.line, "scenarios");
          }
          matrix.cells.push_back(cell);
        }
      }
    }
  }
  return matrix;
}

std::string MatrixJson(const SweepMatrix& matrix) {
  json cells = json::array();
  for (const SweepCell& c : matrix.cells) {
    json grid = json::array();
    for (const auto& [key, value] : c.grid) grid.push_back({{"key", key}, {"value", value}});
    cells.push_back({{"index", c.index},
                     {"id", c.id},
                     {"scenario", c.scenario},
                     {"scenario_name", c.scenario_name},
                     {"mode", c.mode},
                     {"seed", c.seed},
                     {"run_index", c.run_index()},
                     {"grid", grid},
                     {"overrides", c.overrides}});
  }
  const json out = {{"format", "bimslam sweep matrix 1"},
                    {"spec", matrix.spec},
                    {"keys", matrix.keys},
                    {"set", matrix.set},
                    {"cells", cells}};
  return out.dump(2) + "\n";
}

SweepMatrix ParseMatrixJson(const std::string& text, const std::string& source) {
  SweepMatrix m;
  try {
    const json j = json::parse(text);
    if (j.value("format", std::string()) != "bimslam sweep matrix 1") {
      throw InputError(source, "not a sweep matrix (made by bimslam sweep)", 0, "format");
    }
    m.spec = j.at("spec").get<std::string>();
    m.keys = j.at("keys").get<std::vector<std::string>>();
    m.set = j.at("set").get<std::vector<std::string>>();
    for (const json& c : j.at("cells")) {
      SweepCell cell;
      cell.index = c.at("index").get<size_t>();
      cell.id = c.at("id").get<std::string>();
      cell.scenario = c.at("scenario").get<std::string>();
      cell.scenario_name = c.at("scenario_name").get<std::string>();
      cell.mode = c.at("mode").get<std::string>();
      cell.seed = c.at("seed").get<int>();
      for (const json& g : c.at("grid"))
        cell.grid.emplace_back(g.at("key").get<std::string>(), g.at("value").get<std::string>());
      cell.overrides = c.at("overrides").get<std::vector<std::string>>();
      if (cell.index != m.cells.size()) throw InputError(source, "cell indices out of order", 0, "cells");
      m.cells.push_back(cell);
    }
  } catch (const json::exception& e) {
    throw InputError(source, std::string("malformed sweep matrix: ") + e.what());
  }
  return m;
}

SweepMatrix LoadMatrix(const std::string& path) { return ParseMatrixJson(ReadFileBytes(path), path); }

std::string SweepLayout::Matrix() const { return (fs::path(dir) / "matrix.json").string(); }
std::string SweepLayout::CellDir(const SweepCell& cell) const { return (fs::path(dir) / "cells" / cell.id).string(); }
std::string SweepLayout::PartialDir(const SweepCell& cell) const {
  return (fs::path(dir) / "cells" / ".partial" / cell.id).string();
}
std::string SweepLayout::FailureRecord(const SweepCell& cell) const {
  return (fs::path(dir) / "failed" / (cell.id + ".json")).string();
}
std::string SweepLayout::LogDir() const { return (fs::path(dir) / "logs").string(); }
bool SweepLayout::Done(const SweepCell& cell) const {
  return fs::is_regular_file(fs::path(CellDir(cell)) / "cell.json");
}

std::vector<size_t> UnfinishedCells(const SweepMatrix& matrix, const SweepLayout& layout) {
  std::vector<size_t> out;
  for (const SweepCell& c : matrix.cells) {
    if (!layout.Done(c)) out.push_back(c.index);
  }
  return out;
}

void WriteMatrix(const SweepMatrix& matrix, const SweepLayout& layout) {
  std::error_code ec;
  fs::create_directories(layout.dir, ec);
  if (ec) throw InputError(layout.dir, "cannot create the sweep folder: " + ec.message());
  fs::create_directories(fs::path(layout.dir) / "cells", ec);
  fs::create_directories(layout.LogDir(), ec);
  WriteFileAtomically(layout.Matrix(), MatrixJson(matrix));
}

CellOutcome RunSweepCell(const SweepMatrix& matrix, size_t index, const SweepLayout& layout, int threads,
                         const CellProgress& progress) {
  if (index >= matrix.cells.size()) {
    throw InputError(
        layout.Matrix(),
        "no cell " + std::to_string(index) + " (the matrix has " + std::to_string(matrix.cells.size()) + ")", 0,
        "--index");
  }
  const SweepCell& cell = matrix.cells[index];
  if (layout.Done(cell)) return CellOutcome::kSkipped;
  const fs::path partial = layout.PartialDir(cell);
  char host[256] = "?";
  ::gethostname(host, sizeof host - 1);
  if (const std::optional<int> pid = RunningPid(partial / "running.json", host)) {
    throw InputError(partial.string(),
                     "cell " + cell.id + " is being run by process " + std::to_string(*pid) + " on " + host +
                         "; stop it first, or wait",
                     0, "--index");
  }
  std::error_code ec;
  fs::remove_all(partial, ec);  // what a killed attempt left
  fs::create_directories(partial, ec);
  if (ec) throw InputError(partial.string(), "cannot create the cell's folder: " + ec.message());
  WriteFileAtomically((partial / "running.json").string(), json({{"pid", ::getpid()}, {"host", host}}).dump() + "\n");
  const auto started = std::chrono::steady_clock::now();
  try {
    const Scenario scenario = LoadScenario(cell.scenario, cell.overrides);
    const sim::EmbreeDevice device;
    const sim::WorkerPool pool(std::max(1, threads));
    const RunResult result =
        RunScenario(scenario, cell.mode, cell.run_index(), device, pool, partial.string(), progress);
    json grid = json::object();
    for (const auto& [key, value] : cell.grid) grid[key] = value;
    const json record = {
        {"sweep_cell", cell.id},
        {"index", cell.index},
        {"scenario", cell.scenario_name},
        {"scenario_file", fs::path(cell.scenario).filename().string()},
        {"mode", cell.mode},
        {"seed", cell.seed},
        {"run_index", cell.run_index()},
        {"grid", grid},
        {"set", matrix.set},
        {"overrides", cell.overrides},
        {"frames", result.frames},
        {"host", host},
        {"threads", threads},
        {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count()}};
    fs::remove(partial / "running.json", ec);
    WriteFileAtomically((partial / "cell.json").string(), record.dump(2) + "\n");
  } catch (const std::exception& e) {
    fs::create_directories(fs::path(layout.FailureRecord(cell)).parent_path(), ec);
    const json failure = {{"sweep_cell", cell.id}, {"index", cell.index}, {"scenario", cell.scenario_name},
                          {"mode", cell.mode},     {"seed", cell.seed},   {"error", e.what()}};
    try {
      WriteFileAtomically(layout.FailureRecord(cell), failure.dump(2) + "\n");
    } catch (const InputError&) {
      // The run's own error matters more than the record's.
    }
    fs::remove_all(partial, ec);
    throw;
  }
  fs::rename(partial, layout.CellDir(cell), ec);
  if (ec) {
    // Another attempt at the same cell finished first: its result stands.
    std::error_code ignored;
    fs::remove_all(partial, ignored);
    if (!layout.Done(cell))
      throw InputError(layout.CellDir(cell), "cannot move the finished cell into place: " + ec.message());
  }
  fs::remove(layout.FailureRecord(cell), ec);
  return CellOutcome::kRan;
}

std::vector<LocalCellReport> RunLocalSweep(const SweepMatrix& matrix, const SweepLayout& layout,
                                           const std::vector<size_t>& cells, int jobs,
                                           const std::function<std::vector<std::string>(const SweepCell&)>& argv_of,
                                           const std::function<void(const LocalCellReport&)>& done,
                                           const std::atomic<bool>* stop) {
  std::error_code ec;
  fs::create_directories(layout.LogDir(), ec);
  std::atomic<size_t> next{0};
  std::mutex mutex;
  std::vector<LocalCellReport> reports;
  const auto work = [&] {
    for (size_t k = next++; k < cells.size(); k = next++) {
      if (stop && stop->load()) return;
      const SweepCell& cell = matrix.cells.at(cells[k]);
      ProcessOptions options;
      options.stop = stop;
      options.argv = argv_of(cell);
      options.log_path = (fs::path(layout.LogDir()) / (cell.id + ".log")).string();
      const ProcessOutcome outcome = RunProcess(options);
      LocalCellReport report;
      report.index = cell.index;
      report.seconds = outcome.seconds;
      report.log = options.log_path;
      report.ok = outcome.ok() && layout.Done(cell);
      if (!report.ok) {
        switch (outcome.kind) {
          case ProcessOutcome::Kind::kExited:
            report.problem =
                outcome.exit_code == 0 ? "exited without a result" : "exit status " + std::to_string(outcome.exit_code);
            break;
          case ProcessOutcome::Kind::kSignalled:
            report.problem = "killed by signal " + std::to_string(outcome.signal);
            break;
          case ProcessOutcome::Kind::kTimedOut:
            report.problem = "timed out";
            break;
          case ProcessOutcome::Kind::kNotStarted:
            report.problem = "not started: " + outcome.error;
            break;
        }
      }
      const std::lock_guard<std::mutex> lock(mutex);
      reports.push_back(report);
      if (done) done(report);
    }
  };
  std::vector<std::thread> workers;
  for (int i = 0; i < std::max(1, std::min<int>(jobs, static_cast<int>(cells.size()))); ++i) workers.emplace_back(work);
  for (std::thread& t : workers) t.join();
  std::sort(reports.begin(), reports.end(),
            [](const LocalCellReport& a, const LocalCellReport& b) { return a.index < b.index; });
  return reports;
}

std::string ArraySpec(const std::vector<size_t>& indices) {
  std::string out;
  for (size_t i = 0; i < indices.size();) {
    size_t j = i;
    while (j + 1 < indices.size() && indices[j + 1] == indices[j] + 1) ++j;
    out += (out.empty() ? "" : ",") + std::to_string(indices[i]);
    if (j > i) out += "-" + std::to_string(indices[j]);
    i = j + 1;
  }
  return out;
}

std::string SbatchScript(const SweepLayout& layout, const std::string& bimslam, const std::vector<size_t>& indices,
                         const SlurmOptions& options) {
  const auto quoted = [](const std::string& s) {
    std::string out = "'";
    for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
  };
  const std::string dir = fs::absolute(layout.dir).lexically_normal().string();
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# A bimslam sweep as one Slurm job array: task K runs cell K of matrix.json (written by bimslam sweep).\n"
    << "#SBATCH --job-name=" << options.job_name << "\n"
    << "#SBATCH --array=" << ArraySpec(indices) << "\n"
    << "#SBATCH --cpus-per-task=" << options.cpus_per_task << "\n"
    << "#SBATCH --output=" << (fs::path(dir) / "logs" / "slurm-%A_%a.log").string() << "\n";
  for (const std::string& o : options.sbatch_options) s << "#SBATCH " << o << "\n";
  s << "set -euo pipefail\n"
    << "exec " << quoted(bimslam) << " sweep-cell " << quoted((fs::path(dir) / "matrix.json").string())
    << " --index \"$SLURM_ARRAY_TASK_ID\" --threads \"${SLURM_CPUS_PER_TASK:-" << options.cpus_per_task << "}\"\n";
  return s.str();
}

std::optional<std::string> ParseSbatchJobId(const std::string& output) {
  std::istringstream lines(output);
  for (std::string line; std::getline(lines, line);) {
    // --parsable: "ID" or "ID;CLUSTER"; without it: "Submitted batch job ID".
    const std::string prefix = "Submitted batch job ";
    std::string candidate = line.rfind(prefix, 0) == 0 ? line.substr(prefix.size()) : line;
    candidate = candidate.substr(0, candidate.find(';'));
    while (!candidate.empty() && (candidate.back() == '\r' || candidate.back() == ' ')) candidate.pop_back();
    if (!candidate.empty() &&
        std::all_of(candidate.begin(), candidate.end(), [](char c) { return c >= '0' && c <= '9'; })) {
      return candidate;
    }
  }
  return std::nullopt;
}

}  // namespace bimslam::bench
