#include "bimslam/bench/external_peer.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "bimslam/bench/process.h"
#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"
#include "bimslam/sim/dataset_writer.h"
#include "yaml_reader.h"

namespace bimslam::bench {
namespace {

namespace fs = std::filesystem;

constexpr char kPrefix[] = "external:";

bool IsIdentifierChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

class Reader : public YamlReader {
 public:
  using YamlReader::YamlReader;

  std::string Text(const YAML::Node& node, const std::string& key) const {
    const std::string s = Get<std::string>(node, key, "a string");
    if (s.empty()) Fail(node, key, "must not be empty");
    return s;
  }

  // A mapping of names to strings, in file order.
  std::vector<std::pair<std::string, std::string>> Pairs(const YAML::Node& node, const std::string& key,
                                                         bool names_are_placeholders) const {
    if (!node.IsMap()) Fail(node, key, "must be a mapping of names to strings");
    std::vector<std::pair<std::string, std::string>> out;
    for (const auto& item : node) {
      const std::string name = item.first.as<std::string>();
      const bool identifier = !name.empty() && std::all_of(name.begin(), name.end(), IsIdentifierChar);
      if (names_are_placeholders && !identifier) {
        Fail(item.first, key + "." + name, "must be a name of letters, digits and '_' (it is a {placeholder})");
      }
      out.emplace_back(name, Get<std::string>(item.second, key + "." + name, "a string"));
    }
    return out;
  }
};

// The placeholders of the command and environment, besides the peer file's `files`.
const std::vector<std::string>& CommandPlaceholders() {
  static const std::vector<std::string> names = {"exe",  "dataset", "associations", "settings", "trajectory_out",
                                                 "work", "frames"};
  return names;
}

std::string Real(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.9g", v);
  std::string s = b;
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";  // a real, for readers that check
  return s;
}

std::string PeerLabel(const PeerFile& f) { return "peer '" + f.name + "' (" + f.source + ")"; }

}  // namespace

std::string FillTemplate(const std::string& text, const std::map<std::string, std::string>& fields,
                         const std::string& source, const std::string& key) {
  std::string out;
  out.reserve(text.size());
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if ((c == '{' || c == '}') && i + 1 < text.size() && text[i + 1] == c) {
      out += c;
      ++i;
      continue;
    }
    if (c == '{') {
      size_t j = i + 1;
      while (j < text.size() && IsIdentifierChar(text[j])) ++j;
      if (j > i + 1 && j < text.size() && text[j] == '}') {
        const std::string name = text.substr(i + 1, j - i - 1);
        const auto it = fields.find(name);
        if (it == fields.end()) {
          std::string known;
          for (const auto& [n, v] : fields) known += (known.empty() ? "" : ", ") + n;
          throw InputError(source, "unknown placeholder {" + name + "} (known: " + known + ")", 0, key);
        }
        out += it->second;
        i = j;
        continue;
      }
    }
    out += c;  // any other brace is text (a YAML flow mapping, say)
  }
  return out;
}

PeerFile ParsePeerFile(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(source, "invalid YAML: " + e.msg, e.mark.line + 1);
  }
  if (!root.IsMap()) throw InputError(source, "a peer file must be a YAML mapping");
  const Reader r(source);
  r.Keys(root, "",
         {"description", "root_env", "root", "executable", "files", "settings", "command", "environment", "trajectory",
          "timeout_s", "timeout_per_frame_s"});
  PeerFile p;
  p.source = source;
  p.name = fs::path(source).stem().string();
  if (root["description"]) p.description = r.Get<std::string>(root["description"], "description", "a string");
  if (root["root_env"]) p.root_env = r.Text(root["root_env"], "root_env");
  if (root["root"]) p.root = r.Text(root["root"], "root");
  if (!root["executable"]) throw InputError(source, "is required: the program to run", 0, "executable");
  p.executable = r.Text(root["executable"], "executable");
  if (root["files"]) p.files = r.Pairs(root["files"], "files", /*names_are_placeholders=*/true);
  for (const auto& [name, path] : p.files) {
    if (std::find(CommandPlaceholders().begin(), CommandPlaceholders().end(), name) != CommandPlaceholders().end()) {
      throw InputError(source, "'" + name + "' is a placeholder of its own; name the file otherwise",
                       YamlLineOf(root["files"]), "files." + name);
    }
    if (path.empty()) throw InputError(source, "must not be empty", YamlLineOf(root["files"]), "files." + name);
  }
  if (const YAML::Node s = root["settings"]) {
    r.Keys(s, "settings", {"export", "template", "fields"});
    if (s["export"]) p.settings_export = r.Text(s["export"], "settings.export");
    if (s["template"]) p.settings_template = r.Text(s["template"], "settings.template");
    if (p.settings_export.empty() == p.settings_template.empty()) {
      r.Fail(s, "settings", "give exactly one of 'export' (a file of the export) and 'template' (a file to fill in)");
    }
    if (s["fields"]) {
      if (p.settings_template.empty()) r.Fail(s["fields"], "settings.fields", "is for a template only");
      p.settings_fields = r.Pairs(s["fields"], "settings.fields", /*names_are_placeholders=*/true);
    }
  }
  if (!root["command"]) throw InputError(source, "is required: the program and its arguments", 0, "command");
  const YAML::Node command = root["command"];
  if (!command.IsSequence() || command.size() == 0)
    r.Fail(command, "command", "must be a list: the program, then its arguments");
  for (const auto& word : command) p.command.push_back(r.Get<std::string>(word, "command", "a string"));
  if (p.command.front().empty()) r.Fail(command, "command", "the program must not be empty");
  if (root["environment"])
    p.environment = r.Pairs(root["environment"], "environment", /*names_are_placeholders=*/false);
  if (!root["trajectory"]) throw InputError(source, "is required: {file: ..., format: tum}", 0, "trajectory");
  const YAML::Node trajectory = root["trajectory"];
  r.Keys(trajectory, "trajectory", {"file", "format"});
  if (!trajectory["file"])
    r.Fail(trajectory, "trajectory.file", "is required: where the program writes its trajectory");
  p.trajectory_file = r.Text(trajectory["file"], "trajectory.file");
  if (fs::path(p.trajectory_file).is_absolute()) {
    r.Fail(trajectory["file"], "trajectory.file", "must be relative to the program's working folder");
  }
  if (trajectory["format"]) {
    p.trajectory_format = r.Text(trajectory["format"], "trajectory.format");
    if (p.trajectory_format != "tum") {
      r.Fail(trajectory["format"], "trajectory.format", "unknown format (tum: timestamp tx ty tz qx qy qz qw)");
    }
  }
  if (root["timeout_s"]) {
    p.timeout_s = r.Get<double>(root["timeout_s"], "timeout_s", "a number of seconds");
    if (!(p.timeout_s > 0.0)) r.Fail(root["timeout_s"], "timeout_s", "must be positive");
  }
  if (root["timeout_per_frame_s"]) {
    p.timeout_per_frame_s = r.Get<double>(root["timeout_per_frame_s"], "timeout_per_frame_s", "a number of seconds");
    if (!(p.timeout_per_frame_s >= 0.0)) r.Fail(root["timeout_per_frame_s"], "timeout_per_frame_s", "must be >= 0");
  }
  // Every placeholder must be one the run fills in.
  std::map<std::string, std::string> known;
  for (const std::string& n : CommandPlaceholders()) known[n] = "";
  for (const auto& [name, path] : p.files) known[name] = "";
  if (p.settings_export.empty() && p.settings_template.empty()) known.erase("settings");
  for (const std::string& word : p.command) FillTemplate(word, known, source, "command");
  for (const auto& [name, value] : p.environment) FillTemplate(value, known, source, "environment." + name);
  return p;
}

PeerFile LoadPeerFile(const std::string& path) { return ParsePeerFile(ReadFileBytes(path), path); }

std::optional<std::string> ExternalPeerOf(const std::string& mode) {
  if (mode.rfind(kPrefix, 0) != 0) return std::nullopt;
  return mode.substr(sizeof(kPrefix) - 1);
}

std::string PeersFolder() {
  if (const char* env = std::getenv("BIMSLAM_PEERS"); env && *env) return env;
  return std::string(BIMSLAM_SOURCE_DIR) + "/scenarios/peers";
}

std::string FindPeerFile(const std::string& name) {
  if (name.empty()) throw InputError("--mode", "external: needs a peer name or peer file, e.g. external:orbslam3");
  const bool is_path = name.find('/') != std::string::npos || fs::path(name).extension() == ".yaml";
  const std::string path = is_path ? name : (fs::path(PeersFolder()) / (name + ".yaml")).string();
  if (fs::is_regular_file(path)) return path;
  std::string known;
  std::error_code ec;
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(PeersFolder(), ec)) {
    if (entry.path().extension() == ".yaml") names.push_back(entry.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  for (const std::string& n : names) known += (known.empty() ? "" : ", ") + n;
  throw InputError(
      "--mode", "no peer file " + path + " (peers in " + PeersFolder() + ": " + (known.empty() ? "none" : known) + ")");
}

ResolvedPeer ResolvePeer(const PeerFile& file) {
  ResolvedPeer out;
  out.file = file;
  const fs::path peer_dir = fs::absolute(fs::path(file.source)).parent_path();
  const char* env = file.root_env.empty() ? nullptr : std::getenv(file.root_env.c_str());
  if (env && *env) {
    out.root = fs::absolute(env).lexically_normal().string();
  } else if (!file.root.empty()) {
    out.root = (peer_dir / file.root).lexically_normal().string();
  } else if (!file.root_env.empty()) {
    throw InputError(file.source,
                     "the environment variable " + file.root_env + " is not set: point it at the folder " +
                         "that holds " + file.executable + " (or give 'root'); " + PeerLabel(file) +
                         " cannot run without it",
                     0, "root_env");
  } else {
    out.root = peer_dir.string();
  }
  // The executable: absolute, under the root, or (a bare name not under the root) in PATH.
  std::optional<std::string> exe;
  const fs::path given(file.executable);
  if (given.is_absolute()) {
    exe = FindExecutable(given.string());
  } else {
    exe = FindExecutable((fs::path(out.root) / given).lexically_normal().string());
    if (!exe && file.executable.find('/') == std::string::npos) exe = FindExecutable(file.executable);
  }
  if (!exe) {
    const std::string looked =
        given.is_absolute() ? given.string() : (fs::path(out.root) / given).lexically_normal().string();
    throw InputError(file.source,
                     "the executable " + looked + " is not there or not executable: " + PeerLabel(file) +
                         " is not installed" +
                         (file.root_env.empty() ? std::string() : " (set " + file.root_env + " to its folder)"),
                     0, "executable");
  }
  out.paths["exe"] = fs::absolute(*exe).string();
  for (const auto& [name, path] : file.files) {
    const fs::path p = fs::path(path).is_absolute() ? fs::path(path) : fs::path(out.root) / path;
    if (!fs::exists(p)) {
      throw InputError(file.source,
                       "the file " + p.lexically_normal().string() + " is not there: " + PeerLabel(file) +
                           " is not installed" +
                           (file.root_env.empty() ? std::string() : " (set " + file.root_env + " to its folder)"),
                       0, "files." + name);
    }
    out.paths[name] = fs::absolute(p).lexically_normal().string();
  }
  if (!file.settings_template.empty()) {
    const fs::path t = peer_dir / file.settings_template;
    if (!fs::is_regular_file(t)) {
      throw InputError(file.source, "the settings template " + t.string() + " is not there", 0, "settings.template");
    }
  }
  // The command's program: {exe} itself, or a wrapper (xvfb-run, say) that must be installed too.
  std::map<std::string, std::string> fields;
  for (const std::string& n : CommandPlaceholders()) fields[n] = "";
  for (const auto& [name, path] : out.paths) fields[name] = path;
  const std::string program = FillTemplate(file.command.front(), fields, file.source, "command");
  const std::optional<std::string> found = FindExecutable(program);
  if (!found) {
    throw InputError(file.source,
                     "the command's program '" + program + "' is not installed (not found" +
                         (program.find('/') == std::string::npos ? std::string(" in PATH") : "") + ")",
                     0, "command");
  }
  out.program = *found;
  return out;
}

std::map<std::string, std::string> CalibrationFields(const std::string& calibration_yaml) {
  YAML::Node root;
  try {
    root = YAML::Load(ReadFileBytes(calibration_yaml));
  } catch (const YAML::Exception& e) {
    throw InputError(calibration_yaml, "invalid YAML: " + e.msg, e.mark.line + 1);
  }
  const auto number = [&](const YAML::Node& node, const std::string& key) {
    try {
      if (node) return node.as<double>();
    } catch (const YAML::Exception&) {
    }
    throw InputError(calibration_yaml, "must be a number", 0, key);
  };
  const YAML::Node colour = root["colour"];
  std::map<std::string, std::string> f;
  const double fx = number(colour["fx"], "colour.fx");
  f["fx"] = Real(fx);
  f["fy"] = Real(number(colour["fy"], "colour.fy"));
  f["cx"] = Real(number(colour["cx"], "colour.cx"));
  f["cy"] = Real(number(colour["cy"], "colour.cy"));
  f["width"] = std::to_string(std::lround(number(colour["width"], "colour.width")));
  f["height"] = std::to_string(std::lround(number(colour["height"], "colour.height")));
  f["fps"] = std::to_string(std::lround(number(root["fps"], "fps")));
  const double baseline = number(root["baseline_m"], "baseline_m");
  f["baseline_m"] = Real(baseline);
  f["bf"] = Real(fx * baseline);
  f["depth_factor"] = Real(number(root["depth_factor"], "depth_factor"));
  const sim::OrbExtractorSettings orb;
  f["orb_features"] = std::to_string(orb.features);
  f["orb_scale_factor"] = Real(orb.scale_factor);
  f["orb_levels"] = std::to_string(orb.levels);
  f["orb_ini_fast"] = std::to_string(orb.ini_fast);
  f["orb_min_fast"] = std::to_string(orb.min_fast);
  return f;
}

ExportedFrames ReadExportedFrames(const std::string& dataset) {
  ExportedFrames out;
  const std::string associations = (fs::path(dataset) / "associations.txt").string();
  std::istringstream in(ReadFileBytes(associations));
  int line_number = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_number;
    std::istringstream words(line);
    std::string stamp;
    if (!(words >> stamp) || stamp[0] == '#') continue;
    std::int64_t t_ns = 0;
    if (!ParseSecondsToNs(stamp, &t_ns)) throw InputError(associations, "'" + stamp + "' is not a time", line_number);
    out.stamps_ns.push_back(t_ns);
  }
  out.truth = ReadTumTrajectory((fs::path(dataset) / "groundtruth.txt").string());
  if (out.truth.size() != out.stamps_ns.size()) {
    throw InputError(dataset, "associations.txt and groundtruth.txt list different numbers of frames");
  }
  return out;
}

StampedTrajectory OnExportedFrames(const StampedTrajectory& trajectory, const ExportedFrames& frames,
                                   const std::string& source) {
  constexpr std::int64_t kTolerance_ns = 1'000'000;
  std::vector<std::pair<std::int64_t, size_t>> by_time;  // stamps_ns may not be sorted in theory
  for (size_t i = 0; i < frames.stamps_ns.size(); ++i) by_time.emplace_back(frames.stamps_ns[i], i);
  std::sort(by_time.begin(), by_time.end());
  std::vector<bool> taken(frames.stamps_ns.size(), false);
  StampedTrajectory out;
  for (const StampedPose& p : trajectory) {
    const auto it = std::lower_bound(by_time.begin(), by_time.end(), std::make_pair(p.t_ns, size_t{0}));
    size_t best = by_time.size();
    std::int64_t best_gap = kTolerance_ns + 1;
    for (auto c : {it, it == by_time.begin() ? it : it - 1}) {
      if (c == by_time.end()) continue;
      const std::int64_t gap = std::llabs(c->first - p.t_ns);
      if (gap < best_gap) {
        best_gap = gap;
        best = c->second;
      }
    }
    if (best == by_time.size()) {
      throw InputError(source,
                       "the time " + FormatNsAsSeconds(p.t_ns) + " is no frame of the export (none within 1 ms)");
    }
    if (taken[best])
      throw InputError(source, "two poses for the frame at " + FormatNsAsSeconds(frames.stamps_ns[best]));
    taken[best] = true;
    out.push_back({frames.truth[best].t_ns, p.T_w_c});
  }
  std::sort(out.begin(), out.end(), [](const StampedPose& a, const StampedPose& b) { return a.t_ns < b.t_ns; });
  return out;
}

std::string ExternalPeer::WorkDir(const std::string& run_dir) { return (fs::path(run_dir) / "work").string(); }
std::string ExternalPeer::LogPath(const std::string& run_dir) { return (fs::path(run_dir) / "peer.log").string(); }

StampedTrajectory ExternalPeer::Run(const std::string& dataset, const std::string& run_dir, size_t frames,
                                    double* seconds) const {
  const PeerFile& f = peer_.file;
  const std::string work = fs::absolute(WorkDir(run_dir)).string(), log = fs::absolute(LogPath(run_dir)).string();
  std::error_code ec;
  fs::remove_all(work, ec);
  fs::create_directories(work, ec);
  if (ec) throw InputError(work, "cannot be created: " + ec.message());
  const fs::path data = fs::absolute(dataset);
  std::map<std::string, std::string> fields = peer_.paths;
  fields["dataset"] = data.string();
  fields["associations"] = (data / "associations.txt").string();
  fields["trajectory_out"] = (fs::path(work) / f.trajectory_file).string();
  fields["work"] = work;
  fields["frames"] = std::to_string(frames);
  if (!f.settings_export.empty()) {
    fields["settings"] = (data / f.settings_export).string();
    if (!fs::is_regular_file(fields["settings"])) {
      throw InputError(f.source, "the export has no " + f.settings_export, 0, "settings.export");
    }
  } else if (!f.settings_template.empty()) {
    const std::string template_path = (fs::absolute(fs::path(f.source)).parent_path() / f.settings_template).string();
    std::map<std::string, std::string> values = CalibrationFields((data / "calibration.yaml").string());
    for (const auto& [name, value] : f.settings_fields) values[name] = value;
    fields["settings"] = (fs::path(work) / ("settings" + fs::path(f.settings_template).extension().string())).string();
    WriteFileAtomically(fields["settings"], FillTemplate(ReadFileBytes(template_path), values, template_path, ""));
  }
  ProcessOptions options;
  for (const std::string& word : f.command) options.argv.push_back(FillTemplate(word, fields, f.source, "command"));
  options.argv.front() = peer_.program;
  for (const auto& [name, value] : f.environment) {
    options.environment.emplace_back(name, FillTemplate(value, fields, f.source, "environment." + name));
  }
  options.working_dir = work;
  options.log_path = log;
  options.timeout_s = f.timeout_s + f.timeout_per_frame_s * static_cast<double>(frames);
  const ProcessOutcome outcome = RunProcess(options);
  if (seconds) *seconds = outcome.seconds;
  const std::string who = PeerLabel(f);
  switch (outcome.kind) {
    case ProcessOutcome::Kind::kNotStarted:
      throw InputError(log, who + " could not be started: " + outcome.error);
    case ProcessOutcome::Kind::kTimedOut: {
      char limit[128];
      std::snprintf(limit, sizeof limit, "%.1f s (timeout_s %g + timeout_per_frame_s %g x %zu frames)",
                    options.timeout_s, f.timeout_s, f.timeout_per_frame_s, frames);
      throw InputError(log, who + " did not finish within " + limit + " and was stopped; its output is in this log");
    }
    case ProcessOutcome::Kind::kSignalled:
      throw InputError(log, who + " was killed by signal " + std::to_string(outcome.signal) + " (" +
                                strsignal(outcome.signal) + "); its output is in this log");
    case ProcessOutcome::Kind::kExited:
      if (outcome.exit_code != 0) {
        throw InputError(
            log, who + " exited with status " + std::to_string(outcome.exit_code) + "; its output is in this log");
      }
      break;
  }
  const std::string trajectory_path = fields["trajectory_out"];
  if (!fs::is_regular_file(trajectory_path)) {
    throw InputError(log, who + " finished but wrote no trajectory " + trajectory_path + "; its output is in this log");
  }
  StampedTrajectory trajectory;
  try {
    trajectory = ReadTumTrajectory(trajectory_path);
  } catch (const InputError& e) {
    throw InputError(log,
                     who + " wrote a malformed trajectory (" + std::string(e.what()) + "); its output is in this log");
  }
  if (trajectory.empty()) {
    throw InputError(log, who + " wrote an empty trajectory " + trajectory_path + "; its output is in this log");
  }
  try {
    return OnExportedFrames(trajectory, ReadExportedFrames(dataset), trajectory_path);
  } catch (const InputError& e) {
    throw InputError(log,
                     who + " wrote a malformed trajectory (" + std::string(e.what()) + "); its output is in this log");
  }
}

std::optional<ExternalPeer> MakeExternalPeer(const std::string& mode) {
  const std::optional<std::string> name = ExternalPeerOf(mode);
  if (!name) return std::nullopt;
  return ExternalPeer(ResolvePeer(LoadPeerFile(FindPeerFile(*name))));
}

}  // namespace bimslam::bench
