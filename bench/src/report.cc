#include "bimslam/bench/report.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <set>
#include <sstream>

#include "bimslam/bench/sweep.h"
#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"
#include "report_heatmap.h"

namespace bimslam::bench {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const char* const kMissing = "–";
const std::set<std::string> kPriorKeys = {"prior.omit", "prior.deviate"};

struct MetricSource {
  std::string name;
  std::vector<std::string> path;  // in metrics.json
  bool accuracy;                  // failed runs left out, a dash when most failed
};

const std::vector<MetricSource>& MetricSources() {
  static const std::vector<MetricSource> sources = {
      {"ate_rmse_m", {"ate_rmse_m"}, true},
      {"ate_bim_frame_rmse_m", {"ate_bim_frame_rmse_m"}, true},
      {"rpe_m_per_m", {"rpe_m_per_m"}, true},
      {"map_rmse_m", {"map_rmse_m"}, true},
      {"matching_precision", {"wall_matching", "precision"}, false},
      {"matching_precision_coplanar", {"wall_matching", "precision_coplanar"}, false},
      {"match_rate", {"wall_matching", "match_rate"}, false},
      {"matched", {"wall_matching", "matched"}, false},
      {"correct", {"wall_matching", "correct"}, false},
      {"detection_precision", {"wall_detection", "precision"}, false},
      {"detection_recall", {"wall_detection", "recall"}, false},
      {"tracked_fraction", {"tracked_fraction"}, false},
  };
  return sources;
}

bool IsAccuracy(const std::string& metric) {
  for (const MetricSource& m : MetricSources()) {
    if (m.name == metric) return m.accuracy;
  }
  return false;
}

std::optional<double> Number(const json& j, const std::vector<std::string>& path) {
  const json* v = &j;
  for (const std::string& part : path) {
    if (!v->is_object() || !v->contains(part)) return std::nullopt;
    v = &(*v)[part];
  }
  if (!v->is_number()) return std::nullopt;
  return v->get<double>();
}

json ReadJson(const fs::path& path) {
  try {
    return json::parse(ReadFileBytes(path.string()));
  } catch (const json::exception& e) {
    throw InputError(path.string(), std::string("not valid JSON: ") + e.what());
  }
}

ReportRun RunFromMetrics(const json& metrics) {
  ReportRun run;
  run.scenario = metrics.value("scenario", std::string("?"));
  run.mode = metrics.value("mode", std::string("?"));
  run.failed = metrics.value("failed", false);
  for (const MetricSource& m : MetricSources()) {
    if (const std::optional<double> v = Number(metrics, m.path)) run.values[m.name] = *v;
  }
  return run;
}

// Numbers compare as numbers, anything else as text: 0.4 < 0.77 < 1.2, moderate < severe.
bool ValueLess(const std::string& a, const std::string& b) {
  char* end_a = nullptr;
  char* end_b = nullptr;
  const double x = std::strtod(a.c_str(), &end_a), y = std::strtod(b.c_str(), &end_b);
  const bool number_a = !a.empty() && *end_a == '\0', number_b = !b.empty() && *end_b == '\0';
  if (number_a && number_b && x != y) return x < y;
  if (number_a != number_b) return number_a;
  return a < b;
}

bool ConfigLess(const ReportConfig& a, const ReportConfig& b) {
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    if (a[i].first != b[i].first) return a[i].first < b[i].first;
    if (a[i].second != b[i].second) return ValueLess(a[i].second, b[i].second);
  }
  return a.size() < b.size();
}

int ModeRank(const std::string& mode) {
  static const std::vector<std::string> known = {"orb", "walls", "bim"};
  const auto it = std::find(known.begin(), known.end(), mode);
  return it == known.end() ? static_cast<int>(known.size()) : static_cast<int>(it - known.begin());
}

bool ModeLess(const std::string& a, const std::string& b) {
  return ModeRank(a) != ModeRank(b) ? ModeRank(a) < ModeRank(b) : a < b;
}

std::string ConfigText(const ReportConfig& config) {
  std::string out;
  for (const auto& [key, value] : config) out += (out.empty() ? "" : ", ") + key + " = " + value;
  return out.empty() ? "(as the scenarios say)" : out;
}

std::optional<std::string> ValueOf(const ReportConfig& config, const std::string& key) {
  for (const auto& [k, v] : config) {
    if (k == key) return v;
  }
  return std::nullopt;
}

ReportConfig Without(const ReportConfig& config, const std::set<std::string>& keys) {
  ReportConfig out;
  for (const auto& kv : config) {
    if (!keys.count(kv.first)) out.push_back(kv);
  }
  return out;
}

// Only the keys whose values differ between the runs say what a cell is.
void KeepSweptKeys(ReportInputs* inputs) {
  std::map<std::string, std::set<std::string>> values;
  std::set<std::string> keys;
  for (const ReportRun& r : inputs->runs) {
    for (const auto& kv : r.config) keys.insert(kv.first);
  }
  for (const ReportMissing& m : inputs->missing) {
    for (const auto& kv : m.config) keys.insert(kv.first);
  }
  const auto note = [&](const ReportConfig& config) {
    for (const std::string& k : keys) values[k].insert(ValueOf(config, k).value_or(std::string(1, '\0') + "absent"));
  };
  for (const ReportRun& r : inputs->runs) note(r.config);
  for (const ReportMissing& m : inputs->missing) note(m.config);
  std::set<std::string> constant;
  for (const std::string& k : keys) {
    if (values[k].size() < 2) constant.insert(k);
  }
  for (ReportRun& r : inputs->runs) r.config = Without(r.config, constant);
  for (ReportMissing& m : inputs->missing) m.config = Without(m.config, constant);
}

ReportConfig SortedConfig(ReportConfig config) {
  std::sort(config.begin(), config.end());
  return config;
}

// The configuration a cell.json records: a sweep cell's grid, or ci/suite's --set list.
ReportConfig ConfigOfRecord(const json& cell) {
  ReportConfig config;
  if (cell.contains("grid") && cell["grid"].is_object()) {
    for (const auto& [key, value] : cell["grid"].items()) {
      config.emplace_back(key, value.is_string() ? value.get<std::string>() : value.dump());
    }
  } else if (cell.contains("sets") && cell["sets"].is_array()) {
    for (const json& s : cell["sets"]) {
      if (!s.is_string()) continue;
      const std::string text = s.get<std::string>();
      const size_t eq = text.find('=');
      if (eq != std::string::npos) config.emplace_back(text.substr(0, eq), text.substr(eq + 1));
    }
  }
  return SortedConfig(config);
}

std::optional<json> CellRecordAbove(const fs::path& metrics, const fs::path& top) {
  for (fs::path folder = metrics.parent_path();; folder = folder.parent_path()) {
    if (fs::is_regular_file(folder / "cell.json")) return ReadJson(folder / "cell.json");
    if (folder == top || folder == folder.parent_path() || folder.string().size() <= top.string().size()) break;
  }
  return std::nullopt;
}

ReportInputs CollectSweep(const fs::path& dir) {
  const SweepMatrix matrix = LoadMatrix((dir / "matrix.json").string());
  const SweepLayout layout{dir.string()};
  ReportInputs inputs;
  size_t done = 0;
  for (const SweepCell& cell : matrix.cells) {
    ReportConfig config = SortedConfig(cell.grid);
    if (layout.Done(cell)) {
      const fs::path metrics = fs::path(layout.CellDir(cell)) / "metrics.json";
      if (fs::is_regular_file(metrics)) {
        ReportRun run = RunFromMetrics(ReadJson(metrics));
        run.scenario = cell.scenario_name;
        run.mode = cell.mode;
        run.seed = cell.seed;
        run.config = config;
        inputs.runs.push_back(run);
        ++done;
        continue;
      }
    }
    ReportMissing m{cell.scenario_name, cell.mode, cell.seed, config, "not run yet, or stopped"};
    if (fs::is_regular_file(layout.FailureRecord(cell))) {
      m.why = "failed: " + ReadJson(layout.FailureRecord(cell)).value("error", std::string("?"));
    }
    inputs.missing.push_back(m);
  }
  std::string set;
  for (const std::string& s : matrix.set) set += (set.empty() ? "" : ", ") + std::string("`") + s + "`";
  inputs.notes.push_back("Sweep `" + fs::path(matrix.spec).filename().string() +
                         "`: " + std::to_string(matrix.cells.size()) + " cells, " + std::to_string(done) +
                         " with results." + (set.empty() ? "" : " Fixed overrides: " + set + "."));
  return inputs;
}

ReportInputs CollectFolder(const fs::path& dir) {
  std::vector<fs::path> found;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator(); ++it) {
    if (it->is_directory() && it->path().filename() == ".partial") {
      it.disable_recursion_pending();
      continue;
    }
    if (it->is_regular_file() && it->path().filename() == "metrics.json") found.push_back(it->path());
  }
  std::sort(found.begin(), found.end());
  ReportInputs inputs;
  for (const fs::path& path : found) {
    const json metrics = ReadJson(path);
    ReportRun run = RunFromMetrics(metrics);
    run.seed = metrics.value("seed", 0);
    if (const std::optional<json> cell = CellRecordAbove(path, dir)) {
      run.config = ConfigOfRecord(*cell);
      if (cell->contains("seed") && (*cell)["seed"].is_number_integer()) run.seed = (*cell)["seed"].get<int>();
    }
    inputs.runs.push_back(run);
  }
  inputs.notes.push_back("Runs: every metrics.json under the folder (" + std::to_string(found.size()) + ").");
  return inputs;
}

// ---- formatting

std::string Format(const char* format, double v) {
  char text[64];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

std::string Csv(const std::optional<double>& v) { return v ? Format("%.9g", *v) : ""; }

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string CsvLine(const std::vector<std::string>& fields) {
  std::string out;
  for (size_t i = 0; i < fields.size(); ++i) out += (i ? "," : "") + CsvField(fields[i]);
  return out + "\n";
}

json Json(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

std::string MeanStd(const SeedSummary& s, double scale, const char* format = "%.1f") {
  if (!s.mean) return kMissing;
  std::string out = Format(format, scale * *s.mean);
  if (s.std) out += " ± " + Format(format, scale * *s.std);
  return out;
}

std::string Signed(const std::optional<double>& v) { return v ? Format("%+.1f %%", *v) : kMissing; }

std::string MarkdownTable(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows) {
  std::string out = "|";
  for (const std::string& h : header) out += " " + h + " |";
  out += "\n|";
  for (size_t i = 0; i < header.size(); ++i) out += "---|";
  out += "\n";
  for (const auto& row : rows) {
    out += "|";
    for (const std::string& c : row) out += " " + c + " |";
    out += "\n";
  }
  return out;
}

std::string FileSafe(const std::string& text) {
  std::string out;
  for (char c : text) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_';
    out += ok ? c : (c == '.' ? '_' : '-');
  }
  return out;
}

std::optional<double> MeanOf(const std::vector<std::optional<double>>& values) {
  if (values.empty()) return std::nullopt;
  double sum = 0.0;
  for (const auto& v : values) {
    if (!v) return std::nullopt;
    sum += *v;
  }
  return sum / static_cast<double>(values.size());
}

// (walls − bim) / walls in per cent, positive where bim is better: the paper's Diff.
std::optional<double> Diff(const std::optional<double>& walls, const std::optional<double>& bim) {
  if (!walls || !bim || *walls == 0.0) return std::nullopt;
  return 100.0 * (*walls - *bim) / *walls;
}

// (value − nominal) / nominal in per cent, positive where it costs accuracy: the paper's Rel. Err.
std::optional<double> Increase(const std::optional<double>& nominal, const std::optional<double>& value) {
  if (!nominal || !value || *nominal == 0.0) return std::nullopt;
  return 100.0 * (*value - *nominal) / *nominal;
}

// ---- the report's parts

struct Cells {
  std::vector<ReportCell> all;
  std::vector<std::string> scenarios, modes, keys;
  std::vector<ReportConfig> configs;

  const ReportCell* Find(const std::string& scenario, const std::string& mode, const ReportConfig& config) const {
    for (const ReportCell& c : all) {
      if (c.scenario == scenario && c.mode == mode && c.config == config) return &c;
    }
    return nullptr;
  }
  std::optional<double> Mean(const std::string& scenario, const std::string& mode, const ReportConfig& config,
                             const std::string& metric) const {
    const ReportCell* c = Find(scenario, mode, config);
    if (!c || !c->metrics.count(metric)) return std::nullopt;
    return c->metrics.at(metric).mean;
  }
};

Cells Index(const ReportInputs& inputs) {
  Cells cells;
  cells.all = AggregateRuns(inputs);
  std::set<std::string> scenarios, keys;
  std::vector<std::string> modes;
  for (const ReportCell& c : cells.all) {
    scenarios.insert(c.scenario);
    if (std::find(modes.begin(), modes.end(), c.mode) == modes.end()) modes.push_back(c.mode);
    if (std::find(cells.configs.begin(), cells.configs.end(), c.config) == cells.configs.end()) {
      cells.configs.push_back(c.config);
    }
    for (const auto& kv : c.config) keys.insert(kv.first);
  }
  std::sort(modes.begin(), modes.end(), ModeLess);
  std::sort(cells.configs.begin(), cells.configs.end(), ConfigLess);
  cells.scenarios.assign(scenarios.begin(), scenarios.end());
  cells.modes = modes;
  cells.keys.assign(keys.begin(), keys.end());
  return cells;
}

void CellFiles(const Cells& cells, std::map<std::string, std::string>* files) {
  std::vector<std::string> header = {"scenario", "mode"};
  for (const std::string& k : cells.keys) header.push_back(k);
  header.insert(header.end(), {"seeds", "runs", "failed_runs", "missing"});
  for (const std::string& m : ReportMetricNames()) {
    for (const char* part : {"mean", "std", "ci95", "n"}) header.push_back(m + "_" + part);
  }
  header.insert(header.end(), {"correct_sum", "matched_sum"});
  std::string csv = CsvLine(header);
  json rows = json::array();
  for (const ReportCell& c : cells.all) {
    std::vector<std::string> line = {c.scenario, c.mode};
    json config = json::object();
    for (const std::string& k : cells.keys) {
      const std::optional<std::string> v = ValueOf(c.config, k);
      line.push_back(v.value_or(""));
      config[k] = v ? json(*v) : json(nullptr);
    }
    std::string seeds;
    for (int s : c.seeds) seeds += (seeds.empty() ? "" : " ") + std::to_string(s);
    line.insert(line.end(),
                {seeds, std::to_string(c.seeds.size()), std::to_string(c.failed_runs), std::to_string(c.missing)});
    json metrics = json::object();
    for (const std::string& m : ReportMetricNames()) {
      const SeedSummary& s = c.metrics.at(m);
      line.insert(line.end(), {Csv(s.mean), Csv(s.std), Csv(s.ci95), std::to_string(s.n)});
      metrics[m] = {{"mean", Json(s.mean)}, {"std", Json(s.std)}, {"ci95", Json(s.ci95)}, {"n", s.n}};
    }
    line.push_back(c.correct ? std::to_string(*c.correct) : "");
    line.push_back(c.matched ? std::to_string(*c.matched) : "");
    csv += CsvLine(line);
    rows.push_back({{"scenario", c.scenario},
                    {"mode", c.mode},
                    {"config", config},
                    {"seeds", c.seeds},
                    {"failed_runs", c.failed_runs},
                    {"missing", c.missing},
                    {"metrics", metrics},
                    {"correct_sum", c.correct ? json(*c.correct) : json(nullptr)},
                    {"matched_sum", c.matched ? json(*c.matched) : json(nullptr)}});
  }
  (*files)["cells.csv"] = csv;
  (*files)["cells.json"] = rows.dump(2) + "\n";
}

std::string CellsMarkdown(const Cells& cells) {
  std::vector<std::string> header = {"scenario", "mode"};
  for (const std::string& k : cells.keys) header.push_back("`" + k + "`");
  header.insert(header.end(), {"seeds", "failed", "ATE (mm)", "ATE 95 % (mm)", "map RMSE (mm)", "precision, strict (%)",
                               "match rate (%)", "tracked (%)"});
  std::vector<std::vector<std::string>> rows;
  for (const ReportCell& c : cells.all) {
    std::vector<std::string> row = {c.scenario, c.mode};
    for (const std::string& k : cells.keys) row.push_back(ValueOf(c.config, k).value_or(kMissing));
    std::string failures = std::to_string(c.failed_runs);
    if (c.missing) failures += " (+" + std::to_string(c.missing) + " without result)";
    const SeedSummary& ate = c.metrics.at("ate_rmse_m");
    row.insert(row.end(),
               {std::to_string(c.seeds.size()), failures, MeanStd(ate, 1000.0),
                ate.ci95 ? "± " + Format("%.1f", 1000.0 * *ate.ci95) : kMissing,
                MeanStd(c.metrics.at("map_rmse_m"), 1000.0), MeanStd(c.metrics.at("matching_precision"), 100.0),
                MeanStd(c.metrics.at("match_rate"), 100.0), MeanStd(c.metrics.at("tracked_fraction"), 100.0)});
    rows.push_back(row);
  }
  return MarkdownTable(header, rows);
}

// A table per configuration: one row per scenario, one column per mode (mean ± std over seeds),
// and bim's Diff against walls where both ran; the mean row averages the scenarios' means.
std::string ModeTables(const Cells& cells, const std::string& metric, const std::string& label, const std::string& stem,
                       std::map<std::string, std::string>* files) {
  const bool diff = std::find(cells.modes.begin(), cells.modes.end(), "walls") != cells.modes.end() &&
                    std::find(cells.modes.begin(), cells.modes.end(), "bim") != cells.modes.end();
  std::vector<std::string> csv_header = {"scenario"};
  for (const std::string& k : cells.keys) csv_header.push_back(k);
  for (const std::string& m : cells.modes) csv_header.insert(csv_header.end(), {m + "_mean", m + "_std", m + "_n"});
  if (diff) csv_header.push_back("diff_bim_vs_walls_percent");
  std::string csv = CsvLine(csv_header), md;
  json tables = json::array();
  for (const ReportConfig& config : cells.configs) {
    std::vector<std::string> modes;
    for (const std::string& m : cells.modes) {
      for (const std::string& s : cells.scenarios) {
        if (cells.Find(s, m, config) && std::find(modes.begin(), modes.end(), m) == modes.end()) modes.push_back(m);
      }
    }
    const bool config_diff = diff && std::find(modes.begin(), modes.end(), "walls") != modes.end() &&
                             std::find(modes.begin(), modes.end(), "bim") != modes.end();
    std::vector<std::vector<std::string>> rows;
    json jrows = json::array();
    std::vector<std::optional<double>> diffs;
    std::map<std::string, std::vector<std::optional<double>>> means;
    for (const std::string& s : cells.scenarios) {
      bool any = false;
      for (const std::string& m : cells.modes) any = any || cells.Find(s, m, config);
      if (!any) continue;
      std::vector<std::string> row = {s}, line = {s};
      for (const std::string& k : cells.keys) line.push_back(ValueOf(config, k).value_or(""));
      json jmodes = json::object();
      for (const std::string& m : cells.modes) {
        const ReportCell* c = cells.Find(s, m, config);
        const SeedSummary summary = c ? c->metrics.at(metric) : SeedSummary{};
        line.insert(line.end(), {Csv(summary.mean), Csv(summary.std), std::to_string(summary.n)});
        if (std::find(modes.begin(), modes.end(), m) == modes.end()) continue;  // the CSV keeps every column
        row.push_back(c ? MeanStd(summary, 1000.0) : kMissing);
        jmodes[m] = {{"mean", Json(summary.mean)}, {"std", Json(summary.std)}, {"n", summary.n}};
        means[m].push_back(summary.mean);
      }
      json jrow = {{"scenario", s}, {"modes", jmodes}};
      if (diff) {
        const std::optional<double> d =
            Diff(cells.Mean(s, "walls", config, metric), cells.Mean(s, "bim", config, metric));
        line.push_back(Csv(d));
        if (config_diff) {
          diffs.push_back(d);
          row.push_back(Signed(d));
          jrow["diff_bim_vs_walls_percent"] = Json(d);
        }
      }
      rows.push_back(row);
      csv += CsvLine(line);
      jrows.push_back(jrow);
    }
    if (rows.empty()) continue;
    json jmean = json::object();
    if (rows.size() > 1) {
      std::vector<std::string> row = {"**mean** (" + std::to_string(rows.size()) + " scenarios)"};
      for (const std::string& m : modes) {
        const std::optional<double> mean = MeanOf(means[m]);
        row.push_back(mean ? Format("%.1f", 1000.0 * *mean) : kMissing);
        jmean[m] = Json(mean);
      }
      if (config_diff) {
        row.push_back(Signed(MeanOf(diffs)));
        jmean["diff_bim_vs_walls_percent"] = Json(MeanOf(diffs));
      }
      rows.push_back(row);
    }
    std::vector<std::string> header = {"scenario"};
    for (const std::string& m : modes) header.push_back(m);
    if (config_diff) header.push_back("Diff (bim vs walls)");
    json jconfig = json::object();
    for (const auto& [k, v] : config) jconfig[k] = v;
    tables.push_back({{"config", jconfig}, {"rows", jrows}, {"mean", jmean}});
    md += "\n" + label + (cells.keys.empty() ? "" : ", " + ConfigText(config)) + ":\n\n" + MarkdownTable(header, rows);
  }
  (*files)[stem + ".csv"] = csv;
  (*files)[stem + ".json"] = tables.dump(2) + "\n";
  return md;
}

std::string MatchingFiles(const Cells& cells, std::map<std::string, std::string>* files) {
  std::vector<std::string> header = {"scenario", "mode"};
  for (const std::string& k : cells.keys) header.push_back(k);
  header.insert(header.end(), {"precision_mean", "precision_std", "precision_coplanar_mean", "match_rate_mean",
                               "correct_sum", "matched_sum", "detection_precision_mean", "detection_recall_mean"});
  std::string csv = CsvLine(header);
  json rows = json::array();
  std::vector<std::string> md_header = {"scenario", "mode"};
  for (const std::string& k : cells.keys) md_header.push_back("`" + k + "`");
  md_header.insert(md_header.end(), {"precision, strict (%)", "precision, coplanar (%)", "match rate (%)",
                                     "correct / matched", "detection precision (%)", "detection recall (%)"});
  std::vector<std::vector<std::string>> md_rows;
  for (const ReportCell& c : cells.all) {
    if (!c.metrics.at("match_rate").n && !c.metrics.at("detection_precision").n) continue;
    std::vector<std::string> line = {c.scenario, c.mode}, row = {c.scenario, c.mode};
    json config = json::object();
    for (const std::string& k : cells.keys) {
      const std::optional<std::string> v = ValueOf(c.config, k);
      line.push_back(v.value_or(""));
      row.push_back(v.value_or(kMissing));
      config[k] = v ? json(*v) : json(nullptr);
    }
    const auto& m = c.metrics;
    line.insert(line.end(), {Csv(m.at("matching_precision").mean), Csv(m.at("matching_precision").std),
                             Csv(m.at("matching_precision_coplanar").mean), Csv(m.at("match_rate").mean),
                             c.correct ? std::to_string(*c.correct) : "", c.matched ? std::to_string(*c.matched) : "",
                             Csv(m.at("detection_precision").mean), Csv(m.at("detection_recall").mean)});
    row.insert(row.end(),
               {MeanStd(m.at("matching_precision"), 100.0), MeanStd(m.at("matching_precision_coplanar"), 100.0),
                MeanStd(m.at("match_rate"), 100.0),
                c.correct && c.matched ? std::to_string(*c.correct) + " / " + std::to_string(*c.matched) : kMissing,
                MeanStd(m.at("detection_precision"), 100.0), MeanStd(m.at("detection_recall"), 100.0)});
    csv += CsvLine(line);
    md_rows.push_back(row);
    rows.push_back({{"scenario", c.scenario},
                    {"mode", c.mode},
                    {"config", config},
                    {"precision",
                     {{"mean", Json(m.at("matching_precision").mean)}, {"std", Json(m.at("matching_precision").std)}}},
                    {"precision_coplanar", Json(m.at("matching_precision_coplanar").mean)},
                    {"match_rate", Json(m.at("match_rate").mean)},
                    {"correct_sum", c.correct ? json(*c.correct) : json(nullptr)},
                    {"matched_sum", c.matched ? json(*c.matched) : json(nullptr)},
                    {"detection_precision", Json(m.at("detection_precision").mean)},
                    {"detection_recall", Json(m.at("detection_recall").mean)}});
  }
  (*files)["matching.csv"] = csv;
  (*files)["matching.json"] = rows.dump(2) + "\n";
  return md_rows.empty() ? "\nNo run matched or detected walls.\n" : "\n" + MarkdownTable(md_header, md_rows);
}

bool IsNominalPrior(const std::string& key, const std::string& value) {
  if (key == "prior.omit") return value == "0" || value == "0.0";
  std::string compact;
  for (char c : value) {
    if (c != ' ') compact += c;
  }
  return compact == "[0,0]" || compact == "[0.0,0.0]";
}

// A perturbed prior's name in the tables: "omit 0.2", "deviate severe".
std::string PriorSettingName(const ReportConfig& config) {
  std::string out;
  for (const auto& [k, v] : config) {
    if (kPriorKeys.count(k)) out += (out.empty() ? "" : ", ") + k.substr(std::string("prior.").size()) + " " + v;
  }
  return out;
}

// The paper's order: missing walls first, then deviations, each by its level.
bool PriorSettingLess(const ReportConfig& a, const ReportConfig& b) {
  const auto key = [](const ReportConfig& c) {
    std::vector<std::pair<int, std::string>> k;
    for (const auto& [name, value] : c) {
      if (kPriorKeys.count(name)) k.emplace_back(name == "prior.omit" ? 0 : 1, value);
    }
    std::sort(k.begin(), k.end());
    return k;
  };
  const auto ka = key(a), kb = key(b);
  for (size_t i = 0; i < std::min(ka.size(), kb.size()); ++i) {
    if (ka[i].first != kb[i].first) return ka[i].first < kb[i].first;
    if (ka[i].second != kb[i].second) return ValueLess(ka[i].second, kb[i].second);
  }
  return ka.size() < kb.size();
}

// The configurations that share the keys other than the prior's: the nominal prior's and the
// perturbed ones, in the paper's order.
struct PriorGroup {
  std::string others;  // ConfigText of the other keys
  std::optional<ReportConfig> nominal;
  std::vector<ReportConfig> perturbed;
};

std::vector<PriorGroup> PriorGroups(const Cells& cells) {
  std::vector<PriorGroup> groups;
  for (const ReportConfig& config : cells.configs) {
    bool perturbed = false;
    for (const auto& [k, v] : config) perturbed = perturbed || (kPriorKeys.count(k) && !IsNominalPrior(k, v));
    const std::string others = ConfigText(Without(config, kPriorKeys));
    auto it = std::find_if(groups.begin(), groups.end(), [&](const PriorGroup& g) { return g.others == others; });
    if (it == groups.end()) it = groups.insert(groups.end(), PriorGroup{others, std::nullopt, {}});
    if (perturbed) {
      it->perturbed.push_back(config);
    } else {
      it->nominal = config;
    }
  }
  for (PriorGroup& g : groups) std::stable_sort(g.perturbed.begin(), g.perturbed.end(), PriorSettingLess);
  return groups;
}

std::string Millimetres(const std::optional<double>& v) { return v ? Format("%.1f", 1000.0 * *v) : kMissing; }
std::string Percent(const std::optional<double>& v) { return v ? Format("%.1f", 100.0 * *v) : kMissing; }

// One group's table: a row per scenario with the nominal ATE and match rate, then per setting its
// ATE, match rate and Rel. Err.; the CSV lines and JSON rows alongside.
std::string RobustnessTable(const Cells& cells, const PriorGroup& group, std::string* csv, json* tables) {
  std::vector<std::string> header = {"scenario", "nominal ATE (mm)", "nominal MR (%)"};
  for (const ReportConfig& setting : group.perturbed) {
    const std::string name = PriorSettingName(setting);
    header.insert(header.end(), {name + " ATE (mm)", name + " MR (%)", name + " Rel. Err."});
  }
  std::vector<std::vector<std::string>> rows;
  std::vector<std::vector<std::optional<double>>> changes(group.perturbed.size()), ates(group.perturbed.size()),
      rates(group.perturbed.size());
  std::vector<std::optional<double>> base_ates, base_rates;
  json jrows = json::array();
  for (const std::string& scenario : cells.scenarios) {
    const ReportCell* base = cells.Find(scenario, "bim", *group.nominal);
    if (!base) continue;
    const SeedSummary& base_ate = base->metrics.at("ate_rmse_m");
    const std::optional<double> base_mr = base->metrics.at("match_rate").mean;
    base_ates.push_back(base_ate.mean);
    base_rates.push_back(base_mr);
    std::vector<std::string> row = {scenario, MeanStd(base_ate, 1000.0), Percent(base_mr)};
    json jsettings = json::array();
    for (size_t i = 0; i < group.perturbed.size(); ++i) {
      const ReportCell* c = cells.Find(scenario, "bim", group.perturbed[i]);
      const SeedSummary ate = c ? c->metrics.at("ate_rmse_m") : SeedSummary{};
      const std::optional<double> mr = c ? c->metrics.at("match_rate").mean : std::nullopt;
      const std::optional<double> change = Increase(base_ate.mean, ate.mean);
      changes[i].push_back(change);
      ates[i].push_back(ate.mean);
      rates[i].push_back(mr);
      row.insert(row.end(), {c ? MeanStd(ate, 1000.0) : kMissing, Percent(mr), Signed(change)});
      const std::string name = PriorSettingName(group.perturbed[i]);
      *csv += CsvLine({group.others, name, scenario, Csv(base_ate.mean), Csv(base_mr), Csv(ate.mean), Csv(ate.std),
                       Csv(mr), Csv(change)});
      jsettings.push_back({{"setting", name},
                           {"ate_mean_m", Json(ate.mean)},
                           {"ate_std_m", Json(ate.std)},
                           {"match_rate", Json(mr)},
                           {"rel_err_percent", Json(change)}});
    }
    rows.push_back(row);
    jrows.push_back({{"scenario", scenario},
                     {"nominal_ate_m", Json(base_ate.mean)},
                     {"nominal_match_rate", Json(base_mr)},
                     {"settings", jsettings}});
  }
  if (rows.empty()) return "";
  if (rows.size() > 1) {
    std::vector<std::string> row = {"**mean** (" + std::to_string(rows.size()) + " scenarios)",
                                    Millimetres(MeanOf(base_ates)), Percent(MeanOf(base_rates))};
    for (size_t i = 0; i < group.perturbed.size(); ++i) {
      row.insert(row.end(), {Millimetres(MeanOf(ates[i])), Percent(MeanOf(rates[i])), Signed(MeanOf(changes[i]))});
    }
    rows.push_back(row);
  }
  tables->push_back({{"others", group.others}, {"rows", jrows}});
  return "\nbim under perturbed priors against the nominal prior" +
         (group.others == ConfigText({}) ? "" : " (" + group.others + ")") +
         "; Rel. Err. = (perturbed − nominal) / nominal of the mean ATE, positive where the perturbation costs "
         "accuracy; MR = match rate:\n\n" +
         MarkdownTable(header, rows);
}

// Per configuration of the other keys, bim under each perturbed prior against the nominal one.
std::string RobustnessFiles(const Cells& cells, std::map<std::string, std::string>* files) {
  bool swept = false;
  for (const std::string& k : cells.keys) swept = swept || kPriorKeys.count(k);
  if (!swept || std::find(cells.modes.begin(), cells.modes.end(), "bim") == cells.modes.end()) return "";
  std::string csv = CsvLine({"others", "setting", "scenario", "nominal_ate_m", "nominal_match_rate", "ate_mean_m",
                             "ate_std_m", "match_rate", "rel_err_percent"});
  json tables = json::array();
  std::string md;
  for (const PriorGroup& group : PriorGroups(cells)) {
    if (group.nominal && !group.perturbed.empty()) md += RobustnessTable(cells, group, &csv, &tables);
  }
  if (md.empty()) return "";
  (*files)["robustness.csv"] = csv;
  (*files)["robustness.json"] = tables.dump(2) + "\n";
  return md;
}

// One mode over two swept keys: a grid point's value of a metric for a scenario is the mean over
// the configurations at that point (other swept keys averaged over).
struct GridSlice {
  const Cells& cells;
  std::string mode, row_key, column_key;
  std::vector<std::string> rows, columns;

  std::optional<double> At(const std::string& scenario, const std::string& metric, size_t r, size_t c) const {
    std::vector<std::optional<double>> found;
    for (const ReportConfig& config : cells.configs) {
      if (ValueOf(config, row_key) != rows[r] || ValueOf(config, column_key) != columns[c]) continue;
      if (cells.Find(scenario, mode, config)) found.push_back(cells.Mean(scenario, mode, config, metric));
    }
    return MeanOf(found);
  }
};

struct GridPoint {
  std::optional<double> ate_change_percent, ate_mean_m, precision;
  size_t scenarios = 0;
};

// Per point, over the scenarios with any ATE on the slice: the mean of each scenario's ATE change
// against its own mean over the grid, the mean ATE, and the mean strict precision.
std::vector<std::vector<GridPoint>> GridPoints(const GridSlice& slice) {
  const std::vector<std::string>& scenarios = slice.cells.scenarios;
  std::vector<std::vector<std::vector<std::optional<double>>>> ate(scenarios.size());  // [scenario][row][column]
  std::vector<std::optional<double>> grid_mean(scenarios.size());
  for (size_t s = 0; s < scenarios.size(); ++s) {
    std::vector<std::optional<double>> all;
    ate[s].assign(slice.rows.size(), std::vector<std::optional<double>>(slice.columns.size()));
    for (size_t r = 0; r < slice.rows.size(); ++r) {
      for (size_t c = 0; c < slice.columns.size(); ++c) {
        ate[s][r][c] = slice.At(scenarios[s], "ate_rmse_m", r, c);
        if (ate[s][r][c]) all.push_back(ate[s][r][c]);
      }
    }
    grid_mean[s] = MeanOf(all);
  }
  std::vector<std::vector<GridPoint>> points(slice.rows.size(), std::vector<GridPoint>(slice.columns.size()));
  for (size_t r = 0; r < slice.rows.size(); ++r) {
    for (size_t c = 0; c < slice.columns.size(); ++c) {
      std::vector<std::optional<double>> changes, means, precisions;
      for (size_t s = 0; s < scenarios.size(); ++s) {
        if (!grid_mean[s]) continue;  // a scenario without any ATE on this slice
        changes.push_back(Increase(grid_mean[s], ate[s][r][c]));
        means.push_back(ate[s][r][c]);
        precisions.push_back(slice.At(scenarios[s], "matching_precision", r, c));
      }
      points[r][c] = {MeanOf(changes), MeanOf(means), MeanOf(precisions), changes.size()};
    }
  }
  return points;
}

// The slice's CSV, JSON and PNGs into `files`; its part of report.md (empty without values).
std::string HeatMapOutputs(const GridSlice& slice, const std::vector<std::vector<GridPoint>>& points,
                           std::map<std::string, std::string>* files) {
  HeatMap change{"ATE change (%) of " + slice.mode + " against each scenario's grid mean",
                 slice.row_key,
                 slice.column_key,
                 "%",
                 slice.rows,
                 slice.columns,
                 {},
                 true};
  HeatMap precision{"Matching precision, strict (%), " + slice.mode,
                    slice.row_key,
                    slice.column_key,
                    "%",
                    slice.rows,
                    slice.columns,
                    {},
                    false};
  std::string csv =
      CsvLine({slice.row_key, slice.column_key, "ate_change_percent", "ate_mean_m", "precision_mean", "scenarios"});
  json jpoints = json::array();
  bool any_ate = false, any_precision = false;
  for (size_t r = 0; r < points.size(); ++r) {
    change.values.emplace_back();
    precision.values.emplace_back();
    for (size_t c = 0; c < points[r].size(); ++c) {
      const GridPoint& p = points[r][c];
      change.values.back().push_back(p.ate_change_percent);
      precision.values.back().push_back(p.precision ? std::optional<double>(100.0 * *p.precision) : std::nullopt);
      any_ate = any_ate || p.ate_change_percent;
      any_precision = any_precision || p.precision;
      csv += CsvLine({slice.rows[r], slice.columns[c], Csv(p.ate_change_percent), Csv(p.ate_mean_m), Csv(p.precision),
                      std::to_string(p.scenarios)});
      jpoints.push_back({{slice.row_key, slice.rows[r]},
                         {slice.column_key, slice.columns[c]},
                         {"ate_change_percent", Json(p.ate_change_percent)},
                         {"ate_mean_m", Json(p.ate_mean_m)},
                         {"precision_mean", Json(p.precision)}});
    }
  }
  if (!any_ate && !any_precision) return "";
  const std::string stem =
      "heatmap-" + FileSafe(slice.mode) + "-" + FileSafe(slice.row_key) + "-x-" + FileSafe(slice.column_key);
  (*files)[stem + ".csv"] = csv;
  (*files)[stem + ".json"] = jpoints.dump(2) + "\n";
  std::string md = "\n" + slice.mode + ", `" + slice.row_key + "` × `" + slice.column_key + "` ([CSV](" + stem +
                   ".csv), [JSON](" + stem + ".json)):\n\n";
  if (any_ate) {
    (*files)[stem + "-ate-change.png"] = HeatMapPng(change);
    md += "![ATE change](" + stem + "-ate-change.png)\n";
  }
  if (any_precision) {
    (*files)[stem + "-precision.png"] = HeatMapPng(precision);
    md += "![strict precision](" + stem + "-precision.png)\n";
  }
  return md;
}

// For each mode and each pair of swept keys with two values or more each.
std::string HeatMapFiles(const Cells& cells, std::map<std::string, std::string>* files) {
  std::map<std::string, std::vector<std::string>> values;
  for (const ReportConfig& config : cells.configs) {
    for (const auto& [k, v] : config) {
      auto& list = values[k];
      if (std::find(list.begin(), list.end(), v) == list.end()) list.push_back(v);
    }
  }
  for (auto& [k, list] : values) std::sort(list.begin(), list.end(), ValueLess);
  std::string md;
  for (size_t a = 0; a < cells.keys.size(); ++a) {
    for (size_t b = a + 1; b < cells.keys.size(); ++b) {
      const std::string &row_key = cells.keys[a], &column_key = cells.keys[b];
      if (values[row_key].size() < 2 || values[column_key].size() < 2) continue;
      for (const std::string& mode : cells.modes) {
        const GridSlice slice{cells, mode, row_key, column_key, values[row_key], values[column_key]};
        md += HeatMapOutputs(slice, GridPoints(slice), files);
      }
    }
  }
  return md;
}

}  // namespace

const std::vector<std::string>& ReportMetricNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const MetricSource& m : MetricSources()) out.push_back(m.name);
    return out;
  }();
  return names;
}

SeedSummary SummariseSeeds(const std::vector<double>& values) {
  // Student's t, two-sided 95 %, by degrees of freedom 1..30; 1.96 beyond.
  static const double kT[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                              2.201,  2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
                              2.080,  2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042};
  SeedSummary s;
  s.n = values.size();
  if (values.empty()) return s;
  const double mean = std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
  s.mean = mean;
  if (values.size() < 2) return s;
  double squares = 0.0;
  for (double v : values) squares += (v - mean) * (v - mean);
  const double sd = std::sqrt(squares / static_cast<double>(values.size() - 1));
  s.std = sd;
  const size_t dof = values.size() - 1;
  const double t = dof <= 30 ? kT[dof - 1] : 1.96;
  s.ci95 = t * sd / std::sqrt(static_cast<double>(values.size()));
  return s;
}

std::vector<ReportCell> AggregateRuns(const ReportInputs& inputs) {
  struct Key {
    std::string scenario, mode;
    ReportConfig config;
    bool operator<(const Key& o) const {
      if (scenario != o.scenario) return scenario < o.scenario;
      if (config != o.config) return ConfigLess(config, o.config);
      if (mode != o.mode) return ModeLess(mode, o.mode);
      return false;
    }
  };
  std::map<Key, std::vector<const ReportRun*>> runs;
  std::map<Key, size_t> missing;
  for (const ReportRun& r : inputs.runs) runs[{r.scenario, r.mode, r.config}].push_back(&r);
  for (const ReportMissing& m : inputs.missing) {
    ++missing[{m.scenario, m.mode, m.config}];
    runs[{m.scenario, m.mode, m.config}];
  }
  std::vector<ReportCell> cells;
  for (auto& [key, list] : runs) {
    std::sort(list.begin(), list.end(), [](const ReportRun* a, const ReportRun* b) { return a->seed < b->seed; });
    ReportCell cell;
    cell.scenario = key.scenario;
    cell.mode = key.mode;
    cell.config = key.config;
    cell.missing = missing.count(key) ? missing[key] : 0;
    for (const ReportRun* r : list) {
      cell.seeds.push_back(r->seed);
      cell.failed_runs += r->failed ? 1 : 0;
    }
    for (const std::string& metric : ReportMetricNames()) {
      std::vector<double> values;
      const bool accuracy = IsAccuracy(metric);
      for (const ReportRun* r : list) {
        if (accuracy && r->failed) continue;
        const auto it = r->values.find(metric);
        if (it != r->values.end()) values.push_back(it->second);
      }
      // The paper's dash: most of the cell's runs failed.
      if (accuracy && 2 * (list.size() - cell.failed_runs) < list.size()) values.clear();
      cell.metrics[metric] = SummariseSeeds(values);
    }
    bool counts = !list.empty();
    long correct = 0, matched = 0;
    for (const ReportRun* r : list) {
      const auto c = r->values.find("correct"), m = r->values.find("matched");
      if (c == r->values.end() || m == r->values.end()) {
        counts = false;
        break;
      }
      correct += std::lround(c->second);
      matched += std::lround(m->second);
    }
    if (counts) {
      cell.correct = correct;
      cell.matched = matched;
    }
    cells.push_back(cell);
  }
  return cells;
}

ReportInputs CollectReportInputs(const std::string& dir) {
  const fs::path folder = fs::absolute(dir).lexically_normal();
  if (!fs::is_directory(folder)) throw InputError(dir, "no such folder");
  ReportInputs inputs = fs::is_regular_file(folder / "matrix.json") ? CollectSweep(folder) : CollectFolder(folder);
  if (inputs.runs.empty() && inputs.missing.empty()) throw InputError(dir, "holds no metrics.json and no matrix.json");
  KeepSweptKeys(&inputs);
  return inputs;
}

std::map<std::string, std::string> MakeReport(const ReportInputs& inputs) {
  std::map<std::string, std::string> files;
  const Cells cells = Index(inputs);
  CellFiles(cells, &files);
  std::string md = "# bimslam report\n\n";
  for (const std::string& n : inputs.notes) md += n + "\n";
  md += "\n" + std::to_string(inputs.runs.size()) + " runs in " + std::to_string(cells.all.size()) +
        " cells (scenario × mode";
  md += cells.keys.empty() ? "" : " × `" + [&] {
    std::string k;
    for (const std::string& key : cells.keys) k += (k.empty() ? "" : "` × `") + key;
    return k;
  }() + "`";
  md +=
      "), over seeds. Values are mean ± sample std over seeds; the 95 % interval of the mean uses Student's t. "
      "ATE, RPE and map RMSE leave out the runs tracked on less than half their frames (\"failed\") and are a dash "
      "when most of a cell's runs failed, as the paper's tables. Full ATE: every estimated frame, one SE(3) "
      "alignment (metrics.json `ate_rmse_m`).\n";
  if (!inputs.missing.empty()) {
    md += "\n**Cells without results** (" + std::to_string(inputs.missing.size()) + "):\n\n";
    std::vector<std::string> lines;
    for (const ReportMissing& m : inputs.missing) {
      lines.push_back("- " + m.scenario + " " + m.mode + " seed " + std::to_string(m.seed) +
                      (m.config.empty() ? "" : " (" + ConfigText(m.config) + ")") + ": " + m.why + "\n");
    }
    std::sort(lines.begin(), lines.end());
    for (const std::string& l : lines) md += l;
  }
  md +=
      "\n## Per cell\n\n[cells.csv](cells.csv), [cells.json](cells.json) (every metric: mean, std, 95 % interval, "
      "n).\n\n";
  md += CellsMarkdown(cells);
  md +=
      "\n## ATE\n\nFull ATE (mm) per sequence and mode; Diff = (walls − bim) / walls, positive where bim is better "
      "(the paper's Table III). [ate.csv](ate.csv), [ate.json](ate.json).\n";
  md += ModeTables(cells, "ate_rmse_m", "Full ATE (mm)", "ate", &files);
  md +=
      "\n## Map RMSE\n\nMap points against the BIM (mm), as the paper's point-cloud table. "
      "[map_rmse.csv](map_rmse.csv), [map_rmse.json](map_rmse.json).\n";
  md += ModeTables(cells, "map_rmse_m", "Map RMSE vs BIM (mm)", "map_rmse", &files);
  md +=
      "\n## Matching precision\n\nStrict: correct / matched against the pixel labels' face; coplanar also counts a "
      "face in the same plane. [matching.csv](matching.csv), [matching.json](matching.json).\n";
  md += MatchingFiles(cells, &files);
  const std::string robustness = RobustnessFiles(cells, &files);
  if (!robustness.empty()) {
    md += "\n## Robustness to the prior\n\n[robustness.csv](robustness.csv), [robustness.json](robustness.json).\n" +
          robustness;
  }
  const std::string heat = HeatMapFiles(cells, &files);
  if (!heat.empty()) {
    md +=
        "\n## Heat maps\n\nATE change: per scenario (mean ATE at the point − its mean over the grid) / that mean, in "
        "per cent, then the mean over the scenarios (negative is better than the scenario's grid average). "
        "Precision: strict matching precision, the mean over the scenarios. A grey point lacks a scenario's value.\n" +
        heat;
  }
  files["report.md"] = md;
  return files;
}

std::vector<std::string> WriteReport(const std::string& dir, const std::string& out_dir) {
  const std::map<std::string, std::string> files = MakeReport(CollectReportInputs(dir));
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw InputError(out_dir, "cannot create the report folder: " + ec.message());
  std::vector<std::string> names;
  for (const auto& [name, bytes] : files) {
    WriteFileAtomically((fs::path(out_dir) / name).string(), bytes);
    names.push_back(name);
  }
  return names;
}

}  // namespace bimslam::bench
