#include "sim_commands.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <thread>

#include "bimslam/bench/scenario.h"
#include "bimslam/bench/setup.h"
#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"
#include "bimslam/sim/dataset_writer.h"
#include "bimslam/sim/frame_source.h"
#include "bimslam/sim/renderer.h"

namespace bimslam::cli {
namespace {

struct SimArgs {
  std::string scenario;
  std::vector<std::string> sets;  // --set key.path=value, as `run` takes them
  std::string out;
  size_t frames = 0;
  double at = 0.0;
  int run = 0;  // which run of the scenario: noise seed = seed + run, as `run --first-run`
  int threads = 2;
};

cv::Mat DepthColourMap(const Image<float>& depth, double max_m) {
  cv::Mat grey(depth.height(), depth.width(), CV_8UC1);
  for (int v = 0; v < depth.height(); ++v) {
    for (int u = 0; u < depth.width(); ++u) {
      const float z = depth(u, v);
      grey.at<std::uint8_t>(v, u) =
          std::isnan(z) ? 0 : static_cast<std::uint8_t>(std::clamp(1.0 + 254.0 * z / max_m, 1.0, 255.0));
    }
  }
  cv::Mat colour;
  cv::applyColorMap(grey, colour, cv::COLORMAP_TURBO);
  colour.setTo(cv::Scalar(0, 0, 0), grey == 0);  // invalid depth is black
  return colour;
}

cv::Mat LabelMap(const PixelLabels& labels) {
  // A fixed colour per semantic class; wall faces A and B in two shades.
  static const cv::Vec3b kColours[kSemanticClassCount] = {
      {0, 0, 0},      {60, 140, 230}, {90, 90, 90},    {200, 200, 200}, {40, 180, 40},
      {230, 200, 60}, {150, 60, 150}, {40, 40, 200},   {20, 120, 160},  {0, 200, 255},
      {200, 80, 20},  {255, 0, 255},  {120, 200, 120}, {160, 160, 60},  {0, 90, 255}};
  cv::Mat out(labels.semantic.height(), labels.semantic.width(), CV_8UC3);
  for (int v = 0; v < out.rows; ++v) {
    for (int u = 0; u < out.cols; ++u) {
      cv::Vec3b c = kColours[static_cast<int>(labels.semantic(u, v)) % kSemanticClassCount];
      if (labels.wall_face(u, v) < 0) c = cv::Vec3b(c[0] / 2, c[1] / 2, c[2] / 2);
      out.at<cv::Vec3b>(v, u) = c;
    }
  }
  return out;
}

void Caption(cv::Mat& image, const std::string& text) {
  cv::putText(image, text, cv::Point(8, 22), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
}

void RunRender(const SimArgs& args) {
  const bench::Scenario scenario = bench::LoadScenario(args.scenario, args.sets);
  const bench::SimulatedSetup setup = bench::BuildSimulated(scenario);
  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(args.threads);
  const sim::Renderer renderer(setup.scene, bench::RenderOptionsOf(scenario), device, pool);
  // The frame a run gives at that time: the nearest on the depth imager's clock, with that
  // frame's noise in run `args.run`.
  const double rate = scenario.sensor.depth.rate_hz;
  const auto k = static_cast<size_t>(std::llround(std::max(0.0, args.at) * rate));
  const std::int64_t t = setup.trajectory.start_ns() + static_cast<std::int64_t>(std::llround(k * 1e9 / rate));
  if (t > setup.trajectory.end_ns()) {
    throw InputError(args.scenario,
                     "the walk lasts only " +
                         std::to_string((setup.trajectory.end_ns() - setup.trajectory.start_ns()) * 1e-9) + " s",
                     0, "--at");
  }
  const std::uint64_t seed = sim::FrameNoiseSeed(bench::RunSeed(scenario, args.run), k);
  const sim::RenderedFrame f = renderer.Render([&](std::int64_t at) { return setup.trajectory.PoseAt(at); }, t, seed);
  cv::Mat colour(f.colour.height(), f.colour.width(), CV_8UC3);
  for (int v = 0; v < colour.rows; ++v) {
    for (int u = 0; u < colour.cols; ++u) {
      const Rgb8& p = f.colour(u, v);
      colour.at<cv::Vec3b>(v, u) = cv::Vec3b(p.b, p.g, p.r);
    }
  }
  cv::Mat aligned = DepthColourMap(f.depth_aligned, 6.0), labels = LabelMap(f.labels_colour);
  cv::Mat raw = DepthColourMap(f.depth, 6.0);
  cv::resize(raw, raw, colour.size(), 0, 0, cv::INTER_NEAREST);
  Caption(colour, "colour");
  Caption(aligned, "depth aligned to colour (0-6 m)");
  Caption(labels, "labels");
  Caption(raw, "depth imager (0-6 m)");
  cv::Mat top, bottom, sheet;
  cv::hconcat(colour, aligned, top);
  cv::hconcat(labels, raw, bottom);
  cv::vconcat(top, bottom, sheet);
  std::vector<uchar> png;
  const std::string extension = std::filesystem::path(args.out).extension().string();
  if (!cv::imencode(extension.empty() ? ".png" : extension, sheet, png)) {
    throw InputError(args.out, "cannot encode an image of this type (use .png or .jpg)");
  }
  WriteFileAtomically(args.out, std::string(png.begin(), png.end()));
  std::printf("wrote %s: frame %zu, at %.3f s\n", args.out.c_str(), k, (t - setup.trajectory.start_ns()) * 1e-9);
}

void RunExport(const SimArgs& args) {
  const bench::Scenario scenario = bench::LoadScenario(args.scenario, args.sets);
  const bench::SimulatedSetup setup = bench::BuildSimulated(scenario);
  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(args.threads);
  const sim::ExportSummary s = sim::ExportDataset(
      setup.scene, setup.trajectory, bench::ExportSettingsOf(scenario, args.run), device, pool, args.out, args.frames);
  std::printf("wrote %s: %zu frames, %zu IMU samples, %.1f m walked, %.1f s\n", args.out.c_str(), s.frames,
              s.imu_samples, setup.trajectory.PathLength(), s.seconds);
}

}  // namespace

void AddSimCommands(CLI::App& app) {
  auto args = std::make_shared<SimArgs>();
  CLI::App* sim = app.add_subcommand("sim", "The simulated D435i: datasets and quick looks");
  sim->require_subcommand(1);
  const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  args->threads = std::min(cores, 2);

  CLI::App* exp = sim->add_subcommand("export", "Write a simulated sequence as a TUM-style dataset");
  exp->add_option("scenario", args->scenario, "Scenario YAML, as `run` reads it (scenarios/README.md)")->required();
  exp->add_option("--out", args->out, "New output folder")->required();
  exp->add_option("--frames", args->frames, "At most this many frames (default: the whole walk)");
  exp->add_option("--set", args->sets, "Override a scenario key, as in `run`: key.path=value (repeatable)");
  exp->add_option("--run", args->run, "Which run's frames: noise seed = the scenario's seed + RUN (default 0)")
      ->check(CLI::NonNegativeNumber);
  exp->add_option("--threads", args->threads, "Rendering threads");
  exp->callback([args] { RunExport(*args); });

  CLI::App* render = sim->add_subcommand("render", "Contact sheet of one frame: colour, depth, labels");
  render->add_option("scenario", args->scenario, "Scenario YAML, as `run` reads it")->required();
  render->add_option("--at", args->at, "Time along the walk, seconds")->required();
  render->add_option("--out", args->out, "Output image (.png)")->required();
  render->add_option("--set", args->sets, "Override a scenario key, as in `run`: key.path=value (repeatable)");
  render->add_option("--run", args->run, "Which run's noise: seed = the scenario's seed + RUN (default 0)")
      ->check(CLI::NonNegativeNumber);
  render->add_option("--threads", args->threads, "Rendering threads");
  render->callback([args] { RunRender(*args); });
}

}  // namespace bimslam::cli
