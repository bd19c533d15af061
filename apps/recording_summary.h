#pragma once
/// @file
/// What a recording delivered, per stream, for the summary.json of `vigil
/// monitor`, `replay` and `filter`, and the faults found in it.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "perception/frame_sync.h"
#include "perception/recording.h"
#include "pipeline/recording_report.h"
#include "robot/model.h"

namespace vigil::apps {

/// Adds "sensors", "joint_states", "frames_with_held_joint_state",
/// "recording_damage" and "unknown_joint_names" to `summary`, and appends
/// one line per fault (a stream that stopped, a gap, a clock that jumped or
/// disagrees, skipped messages, a blind sensor, frames without a joint state,
/// unknown or missing joints) to `faults`.
void SummariseRecording(const perception::RecordingReader& reader, const robot::Model& model,
                        const perception::FrameSync& sync, double max_joint_gap_s,
                        nlohmann::ordered_json& summary, std::vector<std::string>& faults);

/// Median, p99, max and mean of per-frame values, for summary.json.
nlohmann::ordered_json SeriesStats(std::vector<double> values);

/// One row per sensor of the recording (frames, valid fraction) for a
/// recording report.
void AddSensorRows(const perception::RecordingReader& reader, pipeline::RecordingReport& report);

}  // namespace vigil::apps
