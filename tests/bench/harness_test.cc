#include "bench/harness.h"

#include <gtest/gtest.h>

namespace vigil::bench {
namespace {

TEST(SummariseTest, NearestRankPercentiles) {
  std::vector<double> samples;
  for (int i = 100; i >= 1; --i) samples.push_back(i);  // 1..100, unsorted
  const Result r = Summarise("x", "us", samples);
  EXPECT_EQ(r.n, 100);
  EXPECT_EQ(r.median, 50);
  EXPECT_EQ(r.p99, 99);
  EXPECT_EQ(r.max, 100);
  const Result one = Summarise("y", "us", {7.0});
  EXPECT_EQ(one.median, 7.0);
  EXPECT_EQ(one.p99, 7.0);
}

TEST(ReportTest, RatioIsBaselineOverResultMedian) {
  Report report;
  report.benchmark = "demo";
  report.results.push_back(Summarise("fast", "us", {1.0, 2.0, 3.0}));
  report.results.push_back(Summarise("slow", "us", {10.0, 20.0, 30.0}));
  report.AddRatio("fast", "slow");
  ASSERT_EQ(report.ratios.size(), 1u);
  EXPECT_DOUBLE_EQ(report.ratios[0].value, 10.0);
  const nlohmann::ordered_json j = report.ToJson();
  EXPECT_EQ(j["benchmark"], "demo");
  EXPECT_EQ(j["results"][1]["median"], 20.0);
  EXPECT_EQ(j["ratios"][0]["baseline"], "slow");
  EXPECT_NE(report.ToTable().find("fast"), std::string::npos);
  EXPECT_THROW(report.AddRatio("fast", "missing"), std::logic_error);
}

TEST(TimeEachTest, CallsEveryIterationOnce) {
  int calls = 0;
  const Result r = TimeEach("count", "us", 3, 50, [&](int) { ++calls; });
  EXPECT_EQ(calls, 53);
  EXPECT_EQ(r.n, 50);
  EXPECT_GE(r.median, 0.0);
}

}  // namespace
}  // namespace vigil::bench
