#include "apps/recording_summary.h"

#include <algorithm>
#include <cmath>

#include "bench/harness.h"
#include "robot/checks.h"

namespace vigil::apps {

using nlohmann::ordered_json;

ordered_json SeriesStats(std::vector<double> values) {
  const bench::Result r = bench::Summarise("", "", values);
  double sum = 0;
  for (double v : values) sum += v;
  return {{"median", r.median}, {"p99", r.p99}, {"max", r.max},
          {"mean", values.empty() ? 0.0 : sum / values.size()}};
}

void AddSensorRows(const perception::RecordingReader& reader, pipeline::RecordingReport& report) {
  for (size_t s = 0; s < reader.rig().sensors.size(); ++s) {
    const perception::StreamStats& st = reader.stats().sensors[s];
    report.sensors.push_back({reader.rig().sensors[s].name, st.frames,
                              st.rays > 0 ? static_cast<double>(st.valid_rays) / st.rays : 0.0});
  }
}

void SummariseRecording(const perception::RecordingReader& reader, const robot::Model& model,
                        const perception::FrameSync& sync, double max_joint_gap_s, ordered_json& summary,
                        std::vector<std::string>& faults) {
  const perception::SensorRig& rig = reader.rig();
  const perception::RecordingStats& stats = reader.stats();
  double end_s = stats.joint_states.frames > 0 ? stats.joint_states.last_stamp_s : -INFINITY;
  for (const perception::StreamStats& st : stats.sensors) {
    if (st.frames > 0) end_s = std::max(end_s, st.last_stamp_s);
  }
  if (!stats.damage.empty()) faults.push_back("recording: " + stats.damage);
  const auto stream = [&](const perception::StreamStats& st, const std::string& what) {
    ordered_json skipped = ordered_json::object();
    for (const auto& [reason, count] : st.skipped) skipped[reason] = count;
    ordered_json j = {{"messages", st.messages}, {"skipped", skipped}};
    if (st.frames == 0) {
      faults.push_back(what + " delivered nothing usable (" + std::to_string(st.messages) + " messages)");
      return j;
    }
    const double silent = end_s - st.last_stamp_s;
    j["first_stamp_s"] = st.first_stamp_s;
    j["last_stamp_s"] = st.last_stamp_s;
    j["median_period_s"] = st.median_period_s;
    j["max_gap_s"] = st.max_gap_s;
    j["silent_at_end_s"] = silent;
    j["clock_jumps"] = st.clock_jumps;
    // A gap is a fault when it is over 1 s and over 10 periods.
    const double fault_gap = std::max(1.0, 10 * st.median_period_s);
    if (silent > fault_gap) {
      faults.push_back(what + " stopped: nothing after " + FormatNumber(st.last_stamp_s) + " s, the last " +
                       FormatNumber(silent) + " s of the recording");
    }
    if (st.max_gap_s > fault_gap) faults.push_back(what + ": a gap of " + FormatNumber(st.max_gap_s) + " s");
    if (st.clock_offset_s != 0.0) {
      j["clock_offset_s"] = st.clock_offset_s;
      faults.push_back(what + ": its clock disagrees with the joint states' by " + FormatNumber(-st.clock_offset_s) +
                       " s (by the record time); its stamps were moved onto theirs");
    }
    if (std::isfinite(st.first_record_s) && st.frames > 1) {
      const double record = st.last_record_s - st.first_record_s;
      const double stamps = st.last_own_stamp_s - st.first_own_stamp_s;  // on its own clock
      if (std::abs(stamps - record) > std::max(1.0, 0.01 * record)) {
        faults.push_back(what + ": its stamps span " + FormatNumber(stamps) + " s over " + FormatNumber(record) +
                         " s of record time (a clock running at another rate?)");
      }
    }
    if (st.clock_jumps > 0) {
      j["largest_clock_jump_s"] = st.largest_clock_jump_s;
      faults.push_back(what + ": its clock jumped " + std::to_string(st.clock_jumps) + " time(s), by up to " +
                       FormatNumber(st.largest_clock_jump_s) + " s, first at " +
                       FormatNumber(st.first_clock_jump_at_s) + " s; its later stamps were re-based");
    }
    for (const auto& [reason, count] : st.skipped) {
      faults.push_back(what + ": " + std::to_string(count) + " message(s) skipped: " + reason);
    }
    return j;
  };
  // A sensor that delivers frames but sees nothing: covered, blinded,
  // pointing at the sky, or its data unreadable.
  const auto blind = [&](const perception::StreamStats& st, const std::string& what) {
    if (st.rays == 0) return;
    if (st.valid_rays == 0) {
      faults.push_back(what + ": no return in any of its " + std::to_string(st.frames) + " frames (" +
                       std::to_string(st.nan_or_inf) + " rays NaN, inf or unreadable, " + std::to_string(st.zero) +
                       " zero, " + std::to_string(st.out_of_range) + " beyond max_range, " +
                       std::to_string(st.below_min_range) + " nearer than min_range)");
    }
    if (st.below_min_range > st.rays / 2) {
      faults.push_back(what + ": " + std::to_string(100 * st.below_min_range / st.rays) +
                       "% of its rays read nearer than min_range (a covered or blinded lens?)");
    }
  };
  summary["sensors"] = ordered_json::array();
  for (size_t s = 0; s < rig.sensors.size(); ++s) {
    const perception::StreamStats& st = stats.sensors[s];
    ordered_json j = {{"name", rig.sensors[s].name}, {"frames", st.frames}};
    j.update(stream(st, "sensor '" + rig.sensors[s].name + "'"));
    blind(st, "sensor '" + rig.sensors[s].name + "'");
    const auto found = sync.unplaced_frames().find(static_cast<int>(s));
    const long unplaced = found == sync.unplaced_frames().end() ? 0 : found->second;
    j["frames_without_joint_state"] = unplaced;
    if (unplaced > 0) {
      faults.push_back("sensor '" + rig.sensors[s].name + "': " + std::to_string(unplaced) +
                       " frame(s) not used: no joint state within " + FormatNumber(max_joint_gap_s) +
                       " s of their stamps");
    }
    summary["sensors"].push_back(j);
  }
  if (stats.joint_states.messages > 0) {
    ordered_json j = {{"samples", stats.joint_states.frames}};
    j.update(stream(stats.joint_states, "joint states"));
    summary["joint_states"] = j;
    std::string unknown, missing;
    for (const auto& [name, count] : sync.unknown_joints()) unknown += (unknown.empty() ? "" : ", ") + name;
    const std::vector<bool> seen = sync.dof_seen();
    for (int d = 0; d < model.num_dofs(); ++d) {
      if (!seen[d]) missing += (missing.empty() ? "" : ", ") + model.dofs[d].name;
    }
    if (!unknown.empty()) faults.push_back("joint states name joints the robot does not have (ignored): " + unknown);
    if (!missing.empty() && stats.joint_states.frames > 0) {
      faults.push_back("no joint state gives the robot's joint(s) " + missing + ": taken at their home values");
    }
  } else {
    summary["joint_states"] = {{"samples", 0}};  // the robot is taken to be at its home posture
  }
  // Frames placed with the nearest joint state in time for want of two
  // around their stamp (the rest: interpolated at their stamps).
  summary["frames_with_held_joint_state"] = sync.held_frames();
  summary["frames_across_joint_jumps"] = sync.jump_frames();
  summary["frames_with_a_stale_joint"] = sync.stale_joint_frames();
  if (sync.stale_joint_frames() > 0) {
    faults.push_back(std::to_string(sync.stale_joint_frames()) + " frame(s) not used: some joint's last state was over " +
                     FormatNumber(max_joint_gap_s) + " s older than the frame (a joint-state driver stopped?)");
  }
  if (sync.out_of_order_joint_states() > 0) {
    faults.push_back(std::to_string(sync.out_of_order_joint_states()) +
                     " joint state(s) skipped: older than one already taken");
  }
  for (const auto& [name, moved] : sync.held_motion()) {
    if (moved > 0.01) {
      faults.push_back("joint '" + name + "' is held by the robot model, but moves in the recording (by up to " +
                       FormatNumber(moved) + "): the model is wrong there (give it in extra_dofs, or its home)");
    }
  }
  if (sync.jump_frames() > 0) {
    faults.push_back(std::to_string(sync.jump_frames()) +
                     " frame(s) lie between joint states further apart than the robot can move in their "
                     "interval (over " + FormatNumber(perception::JointTrack::kJumpSlack) +
                     " x the velocity limits): the joints that jumped took the nearer sample");
  }
  if (!stats.damage.empty()) summary["recording_damage"] = stats.damage;
  summary["unknown_joint_names"] = sync.unknown_joints();
}

}  // namespace vigil::apps
