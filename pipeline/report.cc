#include "pipeline/report.h"

#include <cmath>
#include <fstream>
#include <limits>

#include <nlohmann/json.hpp>

#include "robot/errors.h"

namespace vigil::pipeline {

namespace {

// The page: data in a JSON script element, drawn with 2D canvas only.
constexpr const char* kHead = R"html(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>Vigil report</title>
<style>
body{font-family:sans-serif;margin:16px;color:#222}
.plots{display:grid;grid-template-columns:repeat(2,520px);gap:12px}
canvas{border:1px solid #ccc;background:#fff}
#view{cursor:grab}
</style></head><body>
<h1 id="title"></h1>
<p id="status">not drawn</p>
<div class="plots">
<canvas id="errors" width="520" height="240"></canvas>
<canvas id="orientation" width="520" height="240"></canvas>
<canvas id="distance" width="520" height="240"></canvas>
<canvas id="time" width="520" height="240"></canvas>
<canvas id="path" width="520" height="240"></canvas>
</div>
<h2>3D replay (drag to turn)</h2>
<div><input id="frame" type="range" min="0" max="0" value="0" style="width:520px"> <span id="frame_t"></span></div>
<canvas id="view" width="800" height="560"></canvas>
<p>Robot spheres grey, occupied obstacle nodes red, occluded nodes rose, distance lines blue.</p>
<script id="data" type="application/json">)html";

constexpr const char* kTail = R"html(</script>
<script>
"use strict";
const data = JSON.parse(document.getElementById("data").textContent);
document.getElementById("title").textContent = data.title;
function plot(id, title, unit, series) {
  const c = document.getElementById(id), g = c.getContext("2d");
  const L = 56, R = 12, T = 24, B = 30, W = c.width - L - R, H = c.height - T - B;
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const s of series) for (const [x, y] of s.points) {
    if (!Number.isFinite(x) || !Number.isFinite(y)) continue;
    x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
  }
  if (!Number.isFinite(x0)) { x0 = 0; x1 = 1; y0 = 0; y1 = 1; }
  if (s_equal(y0, y1)) { y1 = y0 + 1; }
  if (s_equal(x0, x1)) { x1 = x0 + 1; }
  const sx = x => L + (x - x0) / (x1 - x0) * W, sy = y => T + H - (y - y0) / (y1 - y0) * H;
  g.fillStyle = "#222"; g.font = "13px sans-serif"; g.fillText(title + " [" + unit + "]", L, 16);
  g.strokeStyle = "#888"; g.strokeRect(L, T, W, H);
  g.font = "11px sans-serif";
  for (let i = 0; i <= 4; ++i) {
    const y = y0 + (y1 - y0) * i / 4, x = x0 + (x1 - x0) * i / 4;
    g.fillText(y.toPrecision(3), 2, sy(y) + 4); g.fillText(x.toPrecision(3), sx(x) - 10, T + H + 14);
  }
  series.forEach((s, i) => {
    g.strokeStyle = s.color; g.beginPath(); let first = true;
    for (const [x, y] of s.points) {
      if (!Number.isFinite(y)) { first = true; continue; }
      if (first) g.moveTo(sx(x), sy(y)); else g.lineTo(sx(x), sy(y));
      first = false;
    }
    g.stroke(); g.fillStyle = s.color; g.fillText(s.name, L + 8 + 150 * i, T + 14);
  });
}
function s_equal(a, b) { return Math.abs(a - b) < 1e-12; }
const st = data.steps;
const col = k => st.map(s => [s.t, s[k]]);
plot("errors", "End-effector position error", "cm", [{name: "position", color: "#c22", points: st.map(s => [s.t, 100 * s.position_error])}]);
plot("orientation", "Orientation error arccos(2<q,qt>^2-1)", "deg", [{name: "orientation", color: "#a60", points: col("orientation_error")}]);
plot("distance", data.distance_label, "m", [{name: "distance", color: "#22a", points: col("min_distance")}]);
plot("time", "Computation time per step", "ms", [
  {name: "total", color: "#222", points: col("total_ms")},
  {name: "monitoring", color: "#2a2", points: col("monitoring_ms")},
  {name: "control", color: "#a2a", points: col("control_ms")}]);
const paths = [{name: "platform", color: "#c22", points: st.map(s => [s.base_x, s.base_y])}];
if (data.path_without_people.length) paths.push({name: "without people", color: "#888", points: data.path_without_people});
plot("path", "Platform path (x horizontal, y vertical)", "m", paths);

const view = document.getElementById("view"), vg = view.getContext("2d");
let yaw = -0.6, pitch = 0.45, current = 0, drag = null;
function project(p, centre, scale) {
  const x = p[0] - centre[0], y = p[1] - centre[1], z = p[2] - centre[2];
  const cx = Math.cos(yaw) * x - Math.sin(yaw) * y, cy = Math.sin(yaw) * x + Math.cos(yaw) * y;
  const up = Math.cos(pitch) * z - Math.sin(pitch) * cy, depth = Math.sin(pitch) * z + Math.cos(pitch) * cy;
  return [view.width / 2 + scale * cx, view.height / 2 - scale * up, depth];
}
function draw3d() {
  vg.clearRect(0, 0, view.width, view.height);
  if (!data.frames.length) return 0;
  const f = data.frames[current];
  document.getElementById("frame_t").textContent = "t = " + f.t.toFixed(1) + " s";
  let centre = [0, 0, 0.6];
  if (f.robot.length) { centre = [0, 0, 0]; for (const s of f.robot) { centre[0] += s[0]; centre[1] += s[1]; centre[2] += s[2]; } centre = centre.map(v => v / f.robot.length); }
  const scale = 130, items = [];
  for (const s of f.robot) items.push({p: project(s, centre, scale), r: s[3] * scale, fill: "rgba(120,120,120,0.55)"});
  const half = 0.5 * f.cell * scale;
  for (const c of f.occupied) items.push({p: project(c, centre, scale), box: half, fill: "rgba(220,30,30,0.8)"});
  for (const c of f.occluded) items.push({p: project(c, centre, scale), box: half, fill: "rgba(240,150,170,0.45)"});
  items.sort((a, b) => b.p[2] - a.p[2]);
  for (const it of items) {
    vg.fillStyle = it.fill;
    if (it.box) vg.fillRect(it.p[0] - it.box, it.p[1] - it.box, 2 * it.box, 2 * it.box);
    else { vg.beginPath(); vg.arc(it.p[0], it.p[1], Math.max(it.r, 1), 0, 2 * Math.PI); vg.fill(); }
  }
  vg.strokeStyle = "#16c"; vg.lineWidth = 1.5;
  for (const [a, b] of f.lines) {
    const pa = project(a, centre, scale), pb = project(b, centre, scale);
    vg.beginPath(); vg.moveTo(pa[0], pa[1]); vg.lineTo(pb[0], pb[1]); vg.stroke();
  }
  return items.length;
}
const slider = document.getElementById("frame");
slider.max = Math.max(0, data.frames.length - 1);
slider.addEventListener("input", () => { current = +slider.value; draw3d(); });
view.addEventListener("mousedown", e => { drag = [e.clientX, e.clientY]; });
window.addEventListener("mouseup", () => { drag = null; });
view.addEventListener("mousemove", e => {
  if (!drag) return;
  yaw += (e.clientX - drag[0]) * 0.01; pitch = Math.max(-1.5, Math.min(1.5, pitch + (e.clientY - drag[1]) * 0.01));
  drag = [e.clientX, e.clientY]; draw3d();
});
current = Math.max(0, data.frames.findIndex(f => f.t >= data.closest_t));
slider.value = current;
const drawn = draw3d();
document.getElementById("status").textContent =
    "drawn: 5 plots, " + st.length + " steps, " + data.frames.length + " 3D frames, " + drawn + " items in view";
</script></body></html>
)html";

// Millimetres are enough for the replay and keep the file small.
double Mm(double v) { return std::round(v * 1000.0) / 1000.0; }
nlohmann::json Vec(const Eigen::Vector3f& v) { return {Mm(v.x()), Mm(v.y()), Mm(v.z())}; }

}  // namespace

ReportFrame MakeReportFrame(const robot::Model& model, const robot::Data& data, const fusion::MonitorResult& monitor, double t_s) {
  ReportFrame frame;
  frame.t_s = t_s;
  for (int s = 0; s < model.num_spheres(); ++s) {
    frame.robot_spheres.emplace_back(data.p_WS(0, s), data.p_WS(1, s), data.p_WS(2, s), model.spheres[s].radius);
  }
  const kernels::VoxelGrid& grid = monitor.map.grid;
  frame.cell_m = static_cast<float>(grid.resolution_m);
  const Eigen::Vector2d base(data.p_WS(0, 0), data.p_WS(1, 0));
  for (const fusion::ObstacleSphere& o : monitor.obstacle_spheres()) {
    if ((o.p_W.head<2>() - base).norm() > 2.5) continue;
    const Eigen::Vector3d rel = (o.p_W - grid.origin_W) / grid.resolution_m;
    const std::int64_t index = grid.Index(static_cast<int>(rel.x()), static_cast<int>(rel.y()), static_cast<int>(rel.z()));
    (monitor.map.occupied[index] ? frame.occupied : frame.occluded).push_back(o.p_W.cast<float>());
  }
  for (const fusion::SpherePair& p : monitor.pairs) {
    if (p.obstacle < 0 || p.distance_m > 0.5) continue;
    frame.distance_lines.emplace_back(data.p_WS.col(p.robot_sphere).cast<float>(),
                                      monitor.obstacle_spheres()[p.obstacle].p_W.cast<float>());
  }
  return frame;
}

void WriteReport(const std::filesystem::path& file, const ReportData& data) {
  nlohmann::json j;
  j["title"] = data.title;
  j["distance_label"] = data.distance_label;
  j["steps"] = nlohmann::json::array();
  double closest = std::numeric_limits<double>::infinity(), closest_t = 0;
  for (const ReportStep& s : data.steps) {
    j["steps"].push_back({{"t", s.t_s},
                          {"position_error", s.position_error_m},
                          {"orientation_error", s.orientation_error_deg},
                          {"min_distance", s.min_distance_m},  // non-finite: null, not drawn
                          {"total_ms", s.total_ms},
                          {"monitoring_ms", s.monitoring_ms},
                          {"control_ms", s.control_ms},
                          {"base_x", s.base_x},
                          {"base_y", s.base_y}});
    if (s.min_distance_m < closest) {
      closest = s.min_distance_m;
      closest_t = s.t_s;
    }
  }
  j["closest_t"] = closest_t;  // the replay opens at the closest approach
  j["frames"] = nlohmann::json::array();
  for (const ReportFrame& f : data.frames) {
    nlohmann::json frame;
    frame["t"] = f.t_s;
    frame["cell"] = f.cell_m;
    frame["robot"] = nlohmann::json::array();
    for (const Eigen::Vector4f& s : f.robot_spheres) frame["robot"].push_back({Mm(s.x()), Mm(s.y()), Mm(s.z()), Mm(s.w())});
    frame["occupied"] = nlohmann::json::array();
    for (const Eigen::Vector3f& c : f.occupied) frame["occupied"].push_back(Vec(c));
    frame["occluded"] = nlohmann::json::array();
    for (const Eigen::Vector3f& c : f.occluded) frame["occluded"].push_back(Vec(c));
    frame["lines"] = nlohmann::json::array();
    for (const auto& [a, b] : f.distance_lines) frame["lines"].push_back({Vec(a), Vec(b)});
    j["frames"].push_back(frame);
  }
  j["path_without_people"] = nlohmann::json::array();
  for (const Eigen::Vector2d& p : data.path_without_people) j["path_without_people"].push_back({p.x(), p.y()});
  std::ofstream out(file);
  if (!out) throw InputError(file.string() + ": cannot write the report");
  // "</" cannot appear in JSON numbers or these names; escape it anyway.
  std::string text = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  for (size_t p = text.find("</"); p != std::string::npos; p = text.find("</", p + 2)) text.replace(p, 2, "<\\/");
  out << kHead << text << kTail;
}

}  // namespace vigil::pipeline
