#pragma once
/// @file
/// report.html of `vigil replay` and `vigil filter`: one self-contained page
/// (no network, no external script) about a recording's run, without
/// controller plots (a replay with `--reference` adds its shadow
/// controller's step time): per-stage times per frame (the throughput
/// profile) with their medians and p99, counts per frame (obstacle and free
/// cells, or label counts), each sensor's valid fraction, and a frame viewer
/// of each sensor's depth image with its self-filter labels overlaid. The
/// page writes "drawn: …" into #status when it has drawn.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace vigil::pipeline {

struct RecordingReport {
  std::string title;
  std::vector<double> t_s;  ///< Per step: the frame's stamp.
  /// Named per-step series of times [ms], e.g. {"self_filter", ...}.
  std::vector<std::pair<std::string, std::vector<double>>> stage_ms;
  /// Named per-step counts, e.g. {"obstacle cells", ...}.
  std::vector<std::pair<std::string, std::vector<double>>> counts;
  struct Sensor {
    std::string name;
    long frames = 0;
    double valid_fraction = 0.0;  ///< Returns within range over all rays.
  };
  std::vector<Sensor> sensors;
  /// One image of the frame viewer: a PNG (perception::LabelOverlayPng).
  struct View {
    std::string sensor;
    long index = 0;
    double t_s = 0.0;
    std::vector<std::uint8_t> png;
  };
  std::vector<View> views;
  /// Views kept at most; past it every other one is dropped (AddView).
  size_t max_views = 60;
  long view_stride = 1;

  /// Keeps every view_stride-th frame's view, doubling the stride whenever
  /// more than max_views are kept. `make` is called only for kept frames.
  template <typename MakePng>
  void AddView(const std::string& sensor, long index, double t_s, MakePng make) {
    if (index % view_stride != 0) return;
    views.push_back({sensor, index, t_s, make()});
    if (views.size() <= max_views) return;
    view_stride *= 2;
    std::vector<View> kept;
    for (View& v : views) {
      if (v.index % view_stride == 0) kept.push_back(std::move(v));
    }
    views = std::move(kept);
  }
};

/// @throws InputError when the file cannot be written.
void WriteRecordingReport(const std::filesystem::path& file, const RecordingReport& report);

}  // namespace vigil::pipeline
