#include "pipeline/recording_report.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include <nlohmann/json.hpp>

#include "robot/errors.h"

namespace vigil::pipeline {

namespace {

std::string Base64(const std::vector<std::uint8_t>& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const std::uint32_t b = (static_cast<std::uint32_t>(bytes[i]) << 16) |
                            (i + 1 < bytes.size() ? static_cast<std::uint32_t>(bytes[i + 1]) << 8 : 0u) |
                            (i + 2 < bytes.size() ? static_cast<std::uint32_t>(bytes[i + 2]) : 0u);
    out += kAlphabet[(b >> 18) & 63];
    out += kAlphabet[(b >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(b >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[b & 63] : '=';
  }
  return out;
}

double Quantile(std::vector<double> v, double q) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(std::ceil(q * v.size())) - (q > 0 ? 1 : 0))];
}

constexpr const char* kHead = R"html(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>Vigil recording report</title>
<style>
body{font-family:sans-serif;margin:16px;color:#222}
.plots{display:grid;grid-template-columns:repeat(2,560px);gap:12px}
canvas{border:1px solid #ccc;background:#fff}
table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #ccc;padding:2px 8px;text-align:right}
th:first-child,td:first-child{text-align:left}
#viewer img{max-width:960px;border:1px solid #ccc;image-rendering:pixelated}
.key span{display:inline-block;width:12px;height:12px;margin:0 4px 0 12px;vertical-align:middle}
</style></head><body>
<h1 id="title"></h1>
<p id="status">not drawn</p>
<h2>Stage times per frame</h2>
<table id="stages"><tr><th>stage</th><th>median [ms]</th><th>p99 [ms]</th><th>max [ms]</th></tr></table>
<div class="plots"><canvas id="times" width="560" height="260"></canvas><canvas id="counts" width="560" height="260"></canvas></div>
<h2>Sensors</h2>
<table id="sensors"><tr><th>sensor</th><th>frames</th><th>valid returns</th></tr></table>
<h2>Frames: depth with the self-filter's labels</h2>
<div><select id="sensor"></select> <input id="frame" type="range" min="0" max="0" value="0" style="width:480px"> <span id="frame_t"></span></div>
<p class="key">grey: depth (near bright), <span style="background:#e0b020"></span>obstacle tint
<span style="background:#20c040"></span>robot <span style="background:#3070ff"></span>robot shadow
<span style="background:#e020e0"></span>blocked <span style="background:#000"></span>no return</p>
<div id="viewer"><img id="image" alt="frame"></div>
<script id="data" type="application/json">)html";

constexpr const char* kTail = R"html(</script>
<script>
"use strict";
const data = JSON.parse(document.getElementById("data").textContent);
document.getElementById("title").textContent = data.title;
const colors = ["#222", "#2a2", "#a2a", "#c22", "#22a", "#a60", "#088", "#666"];
function plot(id, title, unit, series) {
  const c = document.getElementById(id), g = c.getContext("2d");
  const L = 64, R = 12, T = 24, B = 30, W = c.width - L - R, H = c.height - T - B;
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const s of series) s.points.forEach(([x, y]) => {
    if (!Number.isFinite(x) || !Number.isFinite(y)) return;
    x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
  });
  if (!Number.isFinite(x0)) { x0 = 0; x1 = 1; y0 = 0; y1 = 1; }
  if (Math.abs(y1 - y0) < 1e-12) y1 = y0 + 1;
  if (Math.abs(x1 - x0) < 1e-12) x1 = x0 + 1;
  const sx = x => L + (x - x0) / (x1 - x0) * W, sy = y => T + H - (y - y0) / (y1 - y0) * H;
  g.fillStyle = "#222"; g.font = "13px sans-serif"; g.fillText(title + " [" + unit + "]", L, 16);
  g.strokeStyle = "#888"; g.strokeRect(L, T, W, H); g.font = "11px sans-serif";
  for (let i = 0; i <= 4; ++i) {
    const y = y0 + (y1 - y0) * i / 4, x = x0 + (x1 - x0) * i / 4;
    g.fillText(y.toPrecision(3), 2, sy(y) + 4); g.fillText(x.toPrecision(3), sx(x) - 10, T + H + 14);
  }
  series.forEach((s, i) => {
    g.strokeStyle = g.fillStyle = colors[i % colors.length]; g.beginPath();
    s.points.forEach(([x, y], k) => { if (k === 0 || s.points.length === 1) g.moveTo(sx(x), sy(y)); g.lineTo(sx(x), sy(y)); });
    if (s.points.length === 1) g.fillRect(sx(s.points[0][0]) - 2, sy(s.points[0][1]) - 2, 4, 4);
    g.stroke(); g.fillText(s.name, L + 8 + 110 * i, T + 14);
  });
  return 1;
}
const series = list => list.map(([name, v]) => ({name, points: v.map((y, k) => [data.t[k], y])}));
let plots = plot("times", "Stage time per frame", "ms", series(data.stage_ms));
plots += plot("counts", "Per frame", "count", series(data.counts));
const stages = document.getElementById("stages");
for (const s of data.stage_summary) {
  const row = stages.insertRow();
  for (const v of [s.name, s.median.toFixed(3), s.p99.toFixed(3), s.max.toFixed(3)]) row.insertCell().textContent = v;
}
const sensors = document.getElementById("sensors");
for (const s of data.sensors) {
  const row = sensors.insertRow();
  for (const v of [s.name, s.frames, (100 * s.valid_fraction).toFixed(1) + "%"]) row.insertCell().textContent = v;
}
const pick = document.getElementById("sensor"), slider = document.getElementById("frame");
const names = [...new Set(data.views.map(v => v.sensor))];
for (const n of names) { const o = document.createElement("option"); o.textContent = n; pick.appendChild(o); }
function views() { return data.views.filter(v => v.sensor === pick.value); }
function show() {
  const list = views();
  slider.max = Math.max(0, list.length - 1);
  const v = list[Math.min(+slider.value, list.length - 1)];
  if (!v) return 0;
  document.getElementById("image").src = "data:image/png;base64," + v.png;
  document.getElementById("frame_t").textContent = "frame " + v.index + ", t = " + v.t.toFixed(3) + " s";
  return 1;
}
pick.addEventListener("change", () => { slider.value = 0; show(); });
slider.addEventListener("input", show);
const shown = show();
document.getElementById("status").textContent = "drawn: " + plots + " plots, " + data.t.length + " frames, " +
    data.sensors.length + " sensors, " + data.views.length + " views, " + shown + " shown";
</script></body></html>
)html";

}  // namespace

void WriteRecordingReport(const std::filesystem::path& file, const RecordingReport& report) {
  nlohmann::json j;
  j["title"] = report.title;
  j["t"] = report.t_s;
  j["stage_ms"] = nlohmann::json::array();
  j["stage_summary"] = nlohmann::json::array();
  for (const auto& [name, values] : report.stage_ms) {
    j["stage_ms"].push_back({name, values});
    j["stage_summary"].push_back({{"name", name},
                                  {"median", Quantile(values, 0.5)},
                                  {"p99", Quantile(values, 0.99)},
                                  {"max", Quantile(values, 1.0)}});
  }
  j["counts"] = nlohmann::json::array();
  for (const auto& [name, values] : report.counts) j["counts"].push_back({name, values});
  j["sensors"] = nlohmann::json::array();
  for (const RecordingReport::Sensor& s : report.sensors) {
    j["sensors"].push_back({{"name", s.name}, {"frames", s.frames}, {"valid_fraction", s.valid_fraction}});
  }
  j["views"] = nlohmann::json::array();
  for (const RecordingReport::View& v : report.views) {
    j["views"].push_back({{"sensor", v.sensor}, {"index", v.index}, {"t", v.t_s}, {"png", Base64(v.png)}});
  }
  std::ofstream out(file);
  if (!out) throw InputError(file.string() + ": cannot write the report");
  std::string text = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  for (size_t p = text.find("</"); p != std::string::npos; p = text.find("</", p + 2)) text.replace(p, 2, "<\\/");
  out << kHead << text << kTail;
  if (!out) throw InputError(file.string() + ": cannot write the report");
}

}  // namespace vigil::pipeline
