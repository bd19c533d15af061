#pragma once
/// @file
/// The small benchmark harness behind `vigil bench <what> [--json]`.
///
/// Every benchmark reports in one JSON form:
///   {"benchmark": "<what>",
///    "results": [{"name", "unit": "us"|"ms", "median", "p99", "max", "n"}],
///    "ratios":  [{"name", "baseline", "value"}]}
/// A ratio is baseline median / result median, both measured in the same
/// process on the same input. A benchmark may add "metrics": named numbers
/// derived from the medians, such as Mrays/s.

#include <chrono>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace vigil::bench {

struct Result {
  std::string name;
  std::string unit;  ///< "us" or "ms".
  double median = 0.0;
  double p99 = 0.0;
  double max = 0.0;
  int n = 0;  ///< Number of timed calls.
};

struct Ratio {
  std::string name;      ///< The measured result.
  std::string baseline;  ///< The result it is compared with.
  double value = 0.0;    ///< baseline.median / name.median (> 1: faster).
};

struct Metric {
  std::string name;  ///< Says its unit, e.g. "selffilter_mrays_per_s".
  double value = 0.0;
};

struct Report {
  std::string benchmark;
  std::vector<Result> results;
  std::vector<Ratio> ratios;
  std::vector<Metric> metrics;

  const Result& Find(const std::string& name) const;
  /// Appends the ratio baseline.median / result.median.
  void AddRatio(const std::string& name, const std::string& baseline);
  nlohmann::ordered_json ToJson() const;
  /// A table a person can read.
  std::string ToTable() const;
};

/// Times `call(i)` once per iteration for i = 0 .. iterations-1, after
/// `warmup` untimed calls, each call on its own with a steady clock, and
/// summarises the per-call times in `unit`.
Result TimeEach(const std::string& name, const std::string& unit,
                int warmup, int iterations, const std::function<void(int)>& call);

/// Median, p99 and max of samples (nearest-rank percentiles).
Result Summarise(const std::string& name, const std::string& unit,
                 std::vector<double> samples);

}  // namespace vigil::bench
