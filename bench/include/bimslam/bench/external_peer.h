// External SLAM programs as peers, as SLAMBench runs them: a batch peer gets the whole sequence
// as a TUM-layout folder (the export `bimslam sim export` writes) and gives back a TUM
// trajectory. A peer file says how to run the program: the command, where its executable and
// files are, its settings (a file of the export, or a template filled from the export's
// calibration.yaml), where it writes the trajectory, and the timeout. `bimslam run --mode
// external:NAME` takes scenarios/peers/NAME.yaml. Schema in scenarios/README.md.
#pragma once

#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "bimslam/core/trajectory_io.h"

namespace bimslam::bench {

struct PeerFile {
  std::string source;  // the peer file
  std::string name;    // its file name without .yaml
  std::string description;
  // Paths of `executable` and `files` are relative to the root: the folder the environment
  // variable root_env names when it is set, else `root` (relative to the peer file's folder;
  // default: that folder).
  std::string root_env;
  std::string root;
  std::string executable;  // {exe}; absolute, relative to the root, or a bare name in PATH
  std::vector<std::pair<std::string, std::string>> files;  // {NAME}: further files under the root
  // The settings file, {settings}: a file of the export, or a template (relative to the peer
  // file's folder) with {field}s filled from calibration.yaml and `settings_fields`.
  std::string settings_export;
  std::string settings_template;
  std::vector<std::pair<std::string, std::string>> settings_fields;
  // The program and its arguments, each with {placeholders}; no shell.
  std::vector<std::string> command;
  std::vector<std::pair<std::string, std::string>> environment;  // values with {placeholders}
  // The trajectory, relative to the program's working folder; "tum": timestamp tx ty tz qx qy qz
  // qw, the camera in the program's world.
  std::string trajectory_file;
  std::string trajectory_format = "tum";
  // The program is stopped after timeout_s + timeout_per_frame_s * frames.
  double timeout_s = 600.0;
  double timeout_per_frame_s = 0.0;
};

// Strict: unknown keys, wrong types, unknown placeholders are InputErrors naming the file, line
// and key.
PeerFile ParsePeerFile(const std::string& text, const std::string& source);
PeerFile LoadPeerFile(const std::string& path);

// "external:NAME" -> NAME; nullopt for the other modes.
std::optional<std::string> ExternalPeerOf(const std::string& mode);
// The folder peer files are looked up in by name: $BIMSLAM_PEERS when set, else the source
// tree's scenarios/peers.
std::string PeersFolder();
// NAME is a path when it has a '/' or ends in .yaml; else NAME.yaml in PeersFolder(). Throws
// InputError naming what was looked for and the peers that are there.
std::string FindPeerFile(const std::string& name);

// A peer file with its executable and files found on this machine.
struct ResolvedPeer {
  PeerFile file;
  std::string root;
  std::string program;                       // the command's first word, found (FindExecutable)
  std::map<std::string, std::string> paths;  // exe and every `files` entry, absolute
};
// Throws one InputError naming the peer file and what is missing (the root's variable unset,
// the executable or a file absent): a peer that is not installed fails the run before anything
// is rendered, it is never skipped.
ResolvedPeer ResolvePeer(const PeerFile& file);

// Template fields of an export's calibration.yaml: fx, fy, cx, cy, width, height (the colour
// camera, which depth is registered to), fps, baseline_m, bf (fx * baseline), depth_factor; and
// the ORB extractor's orb_features, orb_scale_factor, orb_levels, orb_ini_fast, orb_min_fast.
std::map<std::string, std::string> CalibrationFields(const std::string& calibration_yaml);
// {name} replaced by fields[name], "{{" and "}}" by braces; an unknown name is an InputError
// naming `source` and `key`.
std::string FillTemplate(const std::string& text, const std::map<std::string, std::string>& fields,
                         const std::string& source, const std::string& key);

// An export's frames: the stamps as associations.txt gives them to the program, with the exact
// ground truth of each (groundtruth.txt, the same frames in the same order).
struct ExportedFrames {
  std::vector<std::int64_t> stamps_ns;  // associations.txt (microseconds)
  StampedTrajectory truth;              // groundtruth.txt (exact)
};
ExportedFrames ReadExportedFrames(const std::string& dataset);

// A peer's trajectory on the exported frames, at the frames' exact times; stamps are matched to
// the nearest frame within 1 ms. A stamp that matches no frame, or a frame twice, is an
// InputError naming `source`.
StampedTrajectory OnExportedFrames(const StampedTrajectory& trajectory, const ExportedFrames& frames,
                                   const std::string& source);

// The batch peer: one run of the program on an export.
class ExternalPeer {
 public:
  explicit ExternalPeer(ResolvedPeer peer) : peer_(std::move(peer)) {}
  std::string mode() const { return "external:" + peer_.file.name; }
  const PeerFile& file() const { return peer_.file; }

  // The run folder's parts: the program's working folder and its log.
  static std::string WorkDir(const std::string& run_dir);
  static std::string LogPath(const std::string& run_dir);

  // Runs the program on the export `dataset` (of `frames` frames), in WorkDir(run_dir), its
  // output in LogPath(run_dir); returns the trajectory it wrote, on the exported frames.
  // A failed start, a non-zero exit, a signal, the timeout, and a missing, empty or malformed
  // trajectory are each one InputError naming the log. `seconds`: the program's wall time.
  StampedTrajectory Run(const std::string& dataset, const std::string& run_dir, size_t frames,
                        double* seconds = nullptr) const;

 private:
  ResolvedPeer peer_;
};

// The peer of an "external:NAME" mode, found and resolved (FindPeerFile, LoadPeerFile,
// ResolvePeer, each throwing as they say); nullopt for the other modes.
std::optional<ExternalPeer> MakeExternalPeer(const std::string& mode);

}  // namespace bimslam::bench
