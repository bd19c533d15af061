#include "bench/harness.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace vigil::bench {

const Result& Report::Find(const std::string& name) const {
  for (const Result& r : results) {
    if (r.name == name) return r;
  }
  throw std::logic_error("benchmark result '" + name + "' not found");
}

void Report::AddRatio(const std::string& name, const std::string& baseline) {
  ratios.push_back({name, baseline, Find(baseline).median / Find(name).median});
}

nlohmann::ordered_json Report::ToJson() const {
  nlohmann::ordered_json out;
  out["benchmark"] = benchmark;
  out["results"] = nlohmann::ordered_json::array();
  for (const Result& r : results) {
    out["results"].push_back({{"name", r.name}, {"unit", r.unit},
                              {"median", r.median}, {"p99", r.p99},
                              {"max", r.max}, {"n", r.n}});
  }
  out["ratios"] = nlohmann::ordered_json::array();
  for (const Ratio& r : ratios) {
    out["ratios"].push_back(
        {{"name", r.name}, {"baseline", r.baseline}, {"value", r.value}});
  }
  if (!metrics.empty()) {
    out["metrics"] = nlohmann::ordered_json::object();
    for (const Metric& m : metrics) out["metrics"][m.name] = m.value;
  }
  return out;
}

std::string Report::ToTable() const {
  size_t width = 4;
  for (const Result& r : results) width = std::max(width, r.name.size());
  std::ostringstream out;
  out << "benchmark " << benchmark << "\n";
  out << std::left << std::setw(static_cast<int>(width)) << "name"
      << std::right << std::setw(6) << "unit" << std::setw(12) << "median"
      << std::setw(12) << "p99" << std::setw(12) << "max" << std::setw(10)
      << "n" << "\n";
  out << std::fixed << std::setprecision(3);
  for (const Result& r : results) {
    out << std::left << std::setw(static_cast<int>(width)) << r.name
        << std::right << std::setw(6) << r.unit << std::setw(12) << r.median
        << std::setw(12) << r.p99 << std::setw(12) << r.max << std::setw(10)
        << r.n << "\n";
  }
  for (const Ratio& r : ratios) {
    out << "ratio " << r.baseline << " / " << r.name << " = "
        << std::setprecision(2) << r.value << "x\n";
  }
  for (const Metric& m : metrics) {
    out << m.name << " = " << std::setprecision(3) << m.value << "\n";
  }
  return out.str();
}

Result Summarise(const std::string& name, const std::string& unit,
                 std::vector<double> samples) {
  Result result{name, unit, 0.0, 0.0, 0.0, static_cast<int>(samples.size())};
  if (samples.empty()) return result;
  std::sort(samples.begin(), samples.end());
  const auto rank = [&](double p) {
    const size_t k = static_cast<size_t>(std::ceil(p * samples.size()));
    return samples[std::clamp<size_t>(k, 1, samples.size()) - 1];
  };
  result.median = rank(0.5);
  result.p99 = rank(0.99);
  result.max = samples.back();
  return result;
}

Result TimeEach(const std::string& name, const std::string& unit, int warmup,
                int iterations, const std::function<void(int)>& call) {
  using Clock = std::chrono::steady_clock;
  const double scale = unit == "ms" ? 1e-6 : 1e-3;  // from ns
  for (int i = 0; i < warmup; ++i) call(i);
  std::vector<double> samples;
  samples.reserve(iterations);
  for (int i = 0; i < iterations; ++i) {
    const auto start = Clock::now();
    call(i);
    const auto stop = Clock::now();
    samples.push_back(
        std::chrono::duration<double, std::nano>(stop - start).count() * scale);
  }
  return Summarise(name, unit, std::move(samples));
}

}  // namespace vigil::bench
