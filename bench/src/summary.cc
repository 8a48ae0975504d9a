// summary.md and summary.csv of a run folder: the tables over runs grouped by scenario and
// mode (declared in summary.h).
#include "bimslam/bench/summary.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <sstream>

#include "bimslam/core/atomic_file.h"

namespace bimslam::bench {
namespace {

namespace fs = std::filesystem;

// The sequence table: #W, #S, area, L and D per row, and with `named` the walls and spaces.
std::string SequenceRows(const std::vector<std::pair<std::string, SequenceStats>>& rows, bool named) {
  std::ostringstream md;
  md << "| scenario | #W | #S | area (m2) | L (m) | D (s) |" << (named ? " walls in view | spaces |" : "")
     << "\n|---|---|---|---|---|---|" << (named ? "---|---|" : "") << "\n";
  for (const auto& [name, q] : rows) {
    char row[96];
    std::snprintf(row, sizeof(row), " | %zu | %zu | %.0f | %.0f | %.0f |", q.walls_in_view.size(), q.spaces.size(),
                  q.area_m2, q.path_length_m, q.duration_s);
    md << "| " << name << row;
    if (named) {
      std::string walls, spaces;
      for (const std::string& w : q.walls_in_view) walls += (walls.empty() ? "" : " ") + w;
      for (const std::string& n : q.spaces) spaces += (spaces.empty() ? "" : ", ") + n;
      md << ' ' << walls << " | " << spaces << " |";
    }
    md << '\n';
  }
  return md.str();
}

}  // namespace

std::string SequencesMarkdown(const std::vector<Scenario>& scenarios) {
  std::vector<std::pair<std::string, SequenceStats>> rows;
  for (const Scenario& s : scenarios) rows.emplace_back(s.name, DescribeScenario(s));
  return SequenceRows(rows, /*named=*/true);
}

namespace {

// Runs grouped by scenario and mode, both in the order they first appear.
struct Cells {
  std::vector<std::string> scenarios, modes;
  std::map<std::pair<std::string, std::string>, std::vector<const RunResult*>> runs;

  explicit Cells(const std::vector<RunResult>& results) {
    for (const RunResult& r : results) {
      if (std::find(scenarios.begin(), scenarios.end(), r.scenario) == scenarios.end()) scenarios.push_back(r.scenario);
      if (std::find(modes.begin(), modes.end(), r.mode) == modes.end()) modes.push_back(r.mode);
      runs[{r.scenario, r.mode}].push_back(&r);
    }
  }
  const std::vector<const RunResult*>* Find(const std::string& scenario, const std::string& mode) const {
    const auto it = runs.find({scenario, mode});
    return it == runs.end() ? nullptr : &it->second;
  }
};

using Value = std::function<std::optional<double>(const RunResult&)>;

// The mean of a value over a cell's runs that have it. Accuracy values leave failed runs out,
// and a cell most of whose runs failed has none (the paper's dashes); counts, rates and times
// are means over every run.
enum class Over { kTracked, kAll };
std::optional<double> Mean(const std::vector<const RunResult*>* runs, const Value& value, Over over) {
  if (!runs || runs->empty()) return std::nullopt;
  double sum = 0.0;
  size_t with_value = 0, counted = 0;
  for (const RunResult* r : *runs) {
    if (over == Over::kTracked && r->failed()) continue;
    ++counted;
    if (const std::optional<double> v = value(*r)) {
      sum += *v;
      ++with_value;
    }
  }
  if (with_value == 0 || (over == Over::kTracked && 2 * counted < runs->size())) return std::nullopt;
  return sum / with_value;
}

constexpr const char* kMissing = "–";

std::string Format(const std::optional<double>& v, double scale, const char* format) {
  if (!v) return kMissing;
  char b[48];
  std::snprintf(b, sizeof b, format, scale * *v);
  return b;
}

// "a / b / c", or one dash when none of the parts has a value.
std::string Joined(const std::vector<std::string>& parts) {
  if (std::all_of(parts.begin(), parts.end(), [](const std::string& p) { return p == kMissing; })) return kMissing;
  std::string out;
  for (size_t i = 0; i < parts.size(); ++i) out += (i ? " / " : "") + parts[i];
  return out;
}

std::optional<double> Rmse(const std::optional<MapError>& e) {
  return e && e->valid() ? std::optional<double>(e->stats.rmse) : std::nullopt;
}
template <typename T>
std::optional<double> AsDouble(const std::optional<T>& v) {
  return v ? std::optional<double>(static_cast<double>(*v)) : std::nullopt;
}

// Every per-run value the tables and summary.csv show, by name.
std::optional<double> Detection(const RunResult& r, std::optional<double> WallDetectionResult::*field) {
  return r.wall_detection ? (*r.wall_detection).*field : std::nullopt;
}
std::optional<double> DetectionCount(const RunResult& r, size_t WallDetectionResult::*field) {
  return r.wall_detection ? std::optional<double>(static_cast<double>((*r.wall_detection).*field)) : std::nullopt;
}
std::optional<double> PlaneStat(const RunResult& r, ErrorStats MapWallPlaneErrors::*stats, double ErrorStats::*field) {
  if (!r.map_wall_planes || ((*r.map_wall_planes).*stats).count == 0) return std::nullopt;
  return ((*r.map_wall_planes).*stats).*field;
}
std::optional<double> Matching(const RunResult& r, std::optional<double> WallMatchingResult::*field) {
  return r.wall_matching ? (*r.wall_matching).*field : std::nullopt;
}
std::optional<double> MapCount(const RunResult& r) {
  if (r.ate_per_map.empty()) return std::nullopt;
  return static_cast<double>(r.ate_per_map.size());
}
std::optional<double> Loops(const RunResult& r, int LoopScore::*field) {
  return r.loops ? std::optional<double>(static_cast<double>((*r.loops).*field)) : std::nullopt;
}
std::optional<double> LoopMs(const RunResult& r, double LoopScore::*field) {
  return r.loops ? std::optional<double>((*r.loops).*field) : std::nullopt;
}
std::optional<double> MapWalls(const RunResult& r) {
  if (!r.map_wall_planes) return std::nullopt;
  return static_cast<double>(r.map_wall_planes->walls);
}
std::optional<double> MapWallsStable(const RunResult& r) {
  if (!r.map_wall_planes) return std::nullopt;
  return static_cast<double>(std::count_if(r.map_wall_planes->scored.begin(), r.map_wall_planes->scored.end(),
                                           [](const MapWallPlaneError& e) { return e.stable; }));
}
std::optional<double> MapWallsScored(const RunResult& r) {
  if (!r.map_wall_planes) return std::nullopt;
  return static_cast<double>(r.map_wall_planes->scored.size());
}

std::string OverviewTable(const Cells& cells) {
  const Value ate = [](const RunResult& r) { return r.ate_rmse_m; };
  std::ostringstream md;
  md << "Full ATE RMSE in mm: every frame the run estimated, one SE(3) alignment for the whole trajectory (as "
        "`evo_ape -a` and the ivS-Graphs paper; mean over runs; "
     << kMissing << " = tracked on less than half the frames)\n\n| scenario |";
  for (const std::string& m : cells.modes) md << ' ' << m << " |";
  md << "\n|---|";
  for (size_t i = 0; i < cells.modes.size(); ++i) md << "---|";
  md << '\n';
  for (const std::string& sc : cells.scenarios) {
    std::optional<double> best;
    for (const std::string& m : cells.modes) {
      const auto v = Mean(cells.Find(sc, m), ate, Over::kTracked);
      if (v && (!best || *v < *best)) best = v;
    }
    md << "| " << sc << " |";
    for (const std::string& m : cells.modes) {
      const auto v = Mean(cells.Find(sc, m), ate, Over::kTracked);
      const std::string text = Format(v, 1000.0, "%.1f");
      const bool bold = v && best && *v == *best && cells.modes.size() > 1;
      md << ' ' << (bold ? "**" + text + "**" : text) << " |";
    }
    md << '\n';
  }
  return md.str();
}

// One table: a header row, then one row per mode of the scenario.
struct Column {
  std::string title;
  std::function<std::string(const std::vector<const RunResult*>*)> cell;
};
void Table(std::ostringstream& md, const Cells& cells, const std::string& scenario,
           const std::vector<Column>& columns) {
  md << "| mode |";
  for (const Column& c : columns) md << ' ' << c.title << " |";
  md << "\n|---|";
  for (size_t i = 0; i < columns.size(); ++i) md << "---|";
  md << '\n';
  for (const std::string& m : cells.modes) {
    const auto* runs = cells.Find(scenario, m);
    if (!runs) continue;
    md << "| " << m << " |";
    for (const Column& c : columns) md << ' ' << c.cell(runs) << " |";
    md << '\n';
  }
}

// A column of one value: its mean, scaled and formatted.
Column One(std::string title, Value value, Over over, double scale, const char* format) {
  return {std::move(title),
          [=](const std::vector<const RunResult*>* runs) { return Format(Mean(runs, value, over), scale, format); }};
}
// A column of several values joined by " / ".
Column Several(std::string title, std::vector<Value> values, Over over, double scale, const char* format) {
  return {std::move(title), [=](const std::vector<const RunResult*>* runs) {
            std::vector<std::string> parts;
            for (const Value& v : values) parts.push_back(Format(Mean(runs, v, over), scale, format));
            return Joined(parts);
          }};
}

Value PlaneValue(ErrorStats MapWallPlaneErrors::*stats, double ErrorStats::*field) {
  return [=](const RunResult& r) { return PlaneStat(r, stats, field); };
}

// Mean, median and max of one of the map-wall plane statistics.
Column PlaneColumn(std::string title, ErrorStats MapWallPlaneErrors::*stats, double scale, const char* format) {
  return Several(std::move(title),
                 {PlaneValue(stats, &ErrorStats::mean), PlaneValue(stats, &ErrorStats::median),
                  PlaneValue(stats, &ErrorStats::max)},
                 Over::kTracked, scale, format);
}

void ScenarioTables(std::ostringstream& md, const Cells& cells, const std::string& sc) {
  using R = const RunResult&;
  md << "\n### " << sc << "\n\nTrajectory and map (mm; full ATE: every estimated frame, one SE(3) alignment; "
     << "map RMSE over points within 0.5 m of a wall face: the map's points, and the dense cloud "
     << "of keyframe depth at the final poses)\n\n";
  Table(md, cells, sc,
        {One(
             "full ATE", [](R r) { return r.ate_rmse_m; }, Over::kTracked, 1000.0, "%.1f"),
         One(
             "ATE, BIM frame", [](R r) { return r.ate_bim_frame_rmse_m; }, Over::kTracked, 1000.0, "%.1f"),
         One(
             "RPE m/m", [](R r) { return r.rpe_m_per_m; }, Over::kTracked, 1.0, "%.3f"),
         One(
             "tracked", [](R r) { return std::optional<double>(r.tracked_fraction); }, Over::kAll, 100.0, "%.1f %%"),
         One(
             "map vs BIM, points", [](R r) { return Rmse(r.map_error_bim); }, Over::kTracked, 1000.0, "%.0f"),
         One(
             "map vs BIM, dense", [](R r) { return Rmse(r.dense_error_bim); }, Over::kTracked, 1000.0, "%.0f"),
         One(
             "map vs as-built, points", [](R r) { return Rmse(r.map_error_as_built); }, Over::kTracked, 1000.0, "%.0f"),
         One(
             "map vs as-built, dense", [](R r) { return Rmse(r.dense_error_as_built); }, Over::kTracked, 1000.0,
             "%.0f")});
  md << "\nWalls (detection per frame against the labels; map walls against the as-built faces they show; "
        "matching against the BIM)\n\n";
  Table(
      md, cells, sc,
      {One(
           "detection precision", [](R r) { return Detection(r, &WallDetectionResult::precision); }, Over::kAll, 100.0,
           "%.1f %%"),
       One(
           "detection recall", [](R r) { return Detection(r, &WallDetectionResult::recall); }, Over::kAll, 100.0,
           "%.1f %%"),
       Several("detections: all / not a wall / wrong plane",
               {[](R r) { return DetectionCount(r, &WallDetectionResult::detections); },
                [](R r) { return DetectionCount(r, &WallDetectionResult::not_a_wall); },
                [](R r) { return DetectionCount(r, &WallDetectionResult::wrong_plane); }},
               Over::kAll, 1.0, "%.0f"),
       Several("map walls: stable / scored / all",
               {[](R r) { return MapWallsStable(r); }, [](R r) { return MapWallsScored(r); },
                [](R r) { return MapWalls(r); }},
               Over::kAll, 1.0, "%.0f"),
       PlaneColumn("stable walls: angle deg, mean / median / max", &MapWallPlaneErrors::stable_angle_deg, 1.0, "%.2f"),
       PlaneColumn("stable walls: offset mm, mean / median / max", &MapWallPlaneErrors::stable_offset_m, 1000.0,
                   "%.0f"),
       PlaneColumn("all walls: angle deg, mean / median / max", &MapWallPlaneErrors::angle_deg, 1.0, "%.2f"),
       PlaneColumn("all walls: offset mm, mean / median / max", &MapWallPlaneErrors::offset_m, 1000.0, "%.0f"),
       Several("matching precision / coplanar / MR",
               {[](R r) { return Matching(r, &WallMatchingResult::precision); },
                [](R r) { return Matching(r, &WallMatchingResult::precision_coplanar); },
                [](R r) { return Matching(r, &WallMatchingResult::match_rate); }},
               Over::kAll, 100.0, "%.1f %%")});
  md << "\nRuntime (ms; per frame: extraction, whole frame, segmentation, detection; per keyframe: local BA; per "
        "call: structural optimisation, matching; per BIM update: relabelling; alignment per attempt)\n\n";
  Table(md, cells, sc,
        {One(
             "frames/s", [](R r) { return std::optional<double>(r.fps); }, Over::kAll, 1.0, "%.1f"),
         One(
             "extract", [](R r) { return r.runtime.extract_ms_mean; }, Over::kAll, 1.0, "%.1f"),
         One(
             "frame", [](R r) { return r.runtime.track_ms_mean; }, Over::kAll, 1.0, "%.1f"),
         One(
             "segment", [](R r) { return r.runtime.segment_ms_mean; }, Over::kAll, 1.0, "%.1f"),
         One(
             "detect", [](R r) { return r.runtime.detect_ms_mean; }, Over::kAll, 1.0, "%.1f"),
         One(
             "local BA", [](R r) { return r.runtime.local_ba_ms_mean; }, Over::kAll, 1.0, "%.1f"),
         One(
             "structure opt", [](R r) { return r.runtime.opt_ms_mean; }, Over::kAll, 1.0, "%.1f"),
         One(
             "calls", [](R r) { return AsDouble(r.runtime.opt_calls); }, Over::kAll, 1.0, "%.0f"),
         One(
             "match", [](R r) { return r.runtime.match_ms_mean; }, Over::kAll, 1.0, "%.4f"),
         One(
             "relabel", [](R r) { return r.runtime.relabel_ms_mean; }, Over::kAll, 1.0, "%.3f"),
         One(
             "align", [](R r) { return r.runtime.align_ms; }, Over::kAll, 1.0, "%.3f")});
  md << "\nLoop closure (loops detected / verified / accepted, accepted ones false against the ground truth: "
        "relative pose off by more than 0.3 m or 5 deg; ms per keyframe for the query, per accepted loop for the "
        "pose graph)\n\n";
  Table(md, cells, sc,
        {One(
             "detected", [](R r) { return Loops(r, &LoopScore::detected); }, Over::kAll, 1.0, "%.0f"),
         One(
             "verified", [](R r) { return Loops(r, &LoopScore::verified); }, Over::kAll, 1.0, "%.0f"),
         One(
             "accepted", [](R r) { return Loops(r, &LoopScore::accepted); }, Over::kAll, 1.0, "%.0f"),
         One(
             "false", [](R r) { return Loops(r, &LoopScore::false_loops); }, Over::kAll, 1.0, "%.0f"),
         One(
             "query", [](R r) { return LoopMs(r, &LoopScore::query_ms_mean); }, Over::kAll, 1.0, "%.2f"),
         One(
             "pose graph", [](R r) { return LoopMs(r, &LoopScore::pose_graph_ms_mean); }, Over::kAll, 1.0, "%.1f")});
  // Last and labelled as what it is: it drops the dead-reckoned frames and the error of how the
  // maps lie against each other, so it flatters a run that lost track (issue #21).
  md << "\nDiagnostic, not a result (maps: how many the run started after losses; ATE within maps: each map aligned "
        "by itself, dead-reckoned frames dropped; not comparable to the paper, whose ATE is the full one above)\n\n";
  Table(md, cells, sc,
        {One(
             "maps", [](R r) { return MapCount(r); }, Over::kAll, 1.0, "%.0f"),
         One(
             "ATE within maps (diagnostic: each map aligned by itself; not comparable to the paper)",
             [](R r) { return r.ate_within_maps_rmse_m; }, Over::kTracked, 1000.0, "%.1f")});
}

}  // namespace

// The paper's table of sequences, for the simulated scenarios: what each walk covers.
std::string SequenceTable(const Cells& cells) {
  std::vector<std::pair<std::string, SequenceStats>> rows;
  for (const std::string& sc : cells.scenarios) {
    for (const std::string& m : cells.modes) {
      const auto* runs = cells.Find(sc, m);
      if (runs && !runs->empty() && runs->front()->sequence) {
        rows.emplace_back(sc, *runs->front()->sequence);
        break;
      }
    }
  }
  if (rows.empty()) return "";
  return "\nSequences (walls in view for at least 2 s, spaces walked through, their floor area)\n\n" +
         SequenceRows(rows, /*named=*/false);
}

std::string SummaryMarkdown(const std::vector<RunResult>& results) {
  const Cells cells(results);
  std::ostringstream md;
  md << OverviewTable(cells);
  md << SequenceTable(cells);
  for (const std::string& sc : cells.scenarios) ScenarioTables(md, cells, sc);
  return md.str();
}

void WriteSummary(const std::vector<RunResult>& results, const std::string& out_dir) {
  fs::create_directories(out_dir);
  WriteFileAtomically((fs::path(out_dir) / "summary.md").string(), SummaryMarkdown(results));
  using R = const RunResult&;
  // How a column's values are written: as a stream writes them (two of the first columns, as
  // before), as std::to_string writes them, or as whole numbers.
  enum class Text { kStream, kFixed, kCount };
  struct CsvColumn {
    const char* name;
    Value value;
    Text text = Text::kFixed;
  };
  // The columns after the first four, in order (scenarios/README.md lists them); new ones go last.
  const std::vector<CsvColumn> columns = {
      {"tracked_fraction", [](R r) { return std::optional<double>(r.tracked_fraction); }, Text::kStream},
      {"ate_rmse_m", [](R r) { return r.ate_rmse_m; }},
      {"rpe_m_per_m", [](R r) { return r.rpe_m_per_m; }},
      {"fps", [](R r) { return std::optional<double>(r.fps); }, Text::kStream},
      {"ate_bim_frame_rmse_m", [](R r) { return r.ate_bim_frame_rmse_m; }},
      {"map_rmse_m", [](R r) { return Rmse(r.map_error_bim); }},
      {"wall_precision", [](R r) { return Matching(r, &WallMatchingResult::precision); }},
      {"wall_precision_coplanar", [](R r) { return Matching(r, &WallMatchingResult::precision_coplanar); }},
      {"wall_match_rate", [](R r) { return Matching(r, &WallMatchingResult::match_rate); }},
      {"map_rmse_as_built_m", [](R r) { return Rmse(r.map_error_as_built); }},
      {"dense_map_rmse_m", [](R r) { return Rmse(r.dense_error_bim); }},
      {"dense_map_rmse_as_built_m", [](R r) { return Rmse(r.dense_error_as_built); }},
      {"dense_keyframes", [](R r) { return AsDouble(r.dense_keyframes); }, Text::kCount},
      {"detection_precision", [](R r) { return Detection(r, &WallDetectionResult::precision); }},
      {"detection_recall", [](R r) { return Detection(r, &WallDetectionResult::recall); }},
      {"detections", [](R r) { return DetectionCount(r, &WallDetectionResult::detections); }, Text::kCount},
      {"detection_true_positives", [](R r) { return DetectionCount(r, &WallDetectionResult::true_positives); },
       Text::kCount},
      {"detection_not_a_wall", [](R r) { return DetectionCount(r, &WallDetectionResult::not_a_wall); }, Text::kCount},
      {"detection_wrong_plane", [](R r) { return DetectionCount(r, &WallDetectionResult::wrong_plane); }, Text::kCount},
      {"faces_in_view", [](R r) { return DetectionCount(r, &WallDetectionResult::faces_in_view); }, Text::kCount},
      {"faces_found", [](R r) { return DetectionCount(r, &WallDetectionResult::faces_found); }, Text::kCount},
      {"map_walls", [](R r) { return MapWalls(r); }, Text::kCount},
      {"map_walls_scored", [](R r) { return MapWallsScored(r); }, Text::kCount},
      {"map_wall_angle_deg_mean", PlaneValue(&MapWallPlaneErrors::angle_deg, &ErrorStats::mean)},
      {"map_wall_angle_deg_median", PlaneValue(&MapWallPlaneErrors::angle_deg, &ErrorStats::median)},
      {"map_wall_angle_deg_max", PlaneValue(&MapWallPlaneErrors::angle_deg, &ErrorStats::max)},
      {"map_wall_offset_m_mean", PlaneValue(&MapWallPlaneErrors::offset_m, &ErrorStats::mean)},
      {"map_wall_offset_m_median", PlaneValue(&MapWallPlaneErrors::offset_m, &ErrorStats::median)},
      {"map_wall_offset_m_max", PlaneValue(&MapWallPlaneErrors::offset_m, &ErrorStats::max)},
      {"map_walls_stable", [](R r) { return MapWallsStable(r); }, Text::kCount},
      {"map_wall_stable_angle_deg_mean", PlaneValue(&MapWallPlaneErrors::stable_angle_deg, &ErrorStats::mean)},
      {"map_wall_stable_angle_deg_median", PlaneValue(&MapWallPlaneErrors::stable_angle_deg, &ErrorStats::median)},
      {"map_wall_stable_angle_deg_max", PlaneValue(&MapWallPlaneErrors::stable_angle_deg, &ErrorStats::max)},
      {"map_wall_stable_offset_m_mean", PlaneValue(&MapWallPlaneErrors::stable_offset_m, &ErrorStats::mean)},
      {"map_wall_stable_offset_m_median", PlaneValue(&MapWallPlaneErrors::stable_offset_m, &ErrorStats::median)},
      {"map_wall_stable_offset_m_max", PlaneValue(&MapWallPlaneErrors::stable_offset_m, &ErrorStats::max)},
      {"extract_ms_mean", [](R r) { return r.runtime.extract_ms_mean; }},
      {"track_ms_mean", [](R r) { return r.runtime.track_ms_mean; }},
      {"segment_ms_mean", [](R r) { return r.runtime.segment_ms_mean; }},
      {"detect_ms_mean", [](R r) { return r.runtime.detect_ms_mean; }},
      {"local_ba_ms_mean", [](R r) { return r.runtime.local_ba_ms_mean; }},
      {"opt_ms_mean", [](R r) { return r.runtime.opt_ms_mean; }},
      {"opt_calls", [](R r) { return AsDouble(r.runtime.opt_calls); }, Text::kCount},
      {"match_ms_mean", [](R r) { return r.runtime.match_ms_mean; }},
      {"relabel_ms_mean", [](R r) { return r.runtime.relabel_ms_mean; }},
      {"align_ms", [](R r) { return r.runtime.align_ms; }},
      {"maps", [](R r) { return MapCount(r); }, Text::kCount},
      {"ate_within_maps_rmse_m", [](R r) { return r.ate_within_maps_rmse_m; }},
      {"loops_detected", [](R r) { return Loops(r, &LoopScore::detected); }, Text::kCount},
      {"loops_verified", [](R r) { return Loops(r, &LoopScore::verified); }, Text::kCount},
      {"loops_accepted", [](R r) { return Loops(r, &LoopScore::accepted); }, Text::kCount},
      {"loops_false", [](R r) { return Loops(r, &LoopScore::false_loops); }, Text::kCount},
      {"loop_query_ms_mean", [](R r) { return LoopMs(r, &LoopScore::query_ms_mean); }},
      {"loop_pose_graph_ms_mean", [](R r) { return LoopMs(r, &LoopScore::pose_graph_ms_mean); }},
  };
  std::ostringstream csv;
  csv << "scenario,mode,seed,frames";
  for (const CsvColumn& c : columns) csv << ',' << c.name;
  csv << '\n';
  // Empty where a run has no value.
  const auto cell = [](const std::optional<double>& v, Text text) -> std::string {
    if (!v) return "";
    if (text == Text::kCount) return std::to_string(std::llround(*v));
    if (text == Text::kFixed) return std::to_string(*v);
    std::ostringstream s;
    s << *v;
    return s.str();
  };
  for (const RunResult& r : results) {
    csv << r.scenario << ',' << r.mode << ',' << r.seed << ',' << r.frames;
    for (const CsvColumn& c : columns) csv << ',' << cell(c.value(r), c.text);
    csv << '\n';
  }
  WriteFileAtomically((fs::path(out_dir) / "summary.csv").string(), csv.str());
}

}  // namespace bimslam::bench
