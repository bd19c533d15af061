#pragma once
/// @file
/// Reading sensors from YAML: the `sensors:` list of a sensor rig file, a
/// world file or a recording manifest. Format in data/sensors/README.md.

#include <filesystem>

#include "perception/sensor.h"
#include "robot/model.h"
#include "robot/yaml_reader.h"

namespace vigil::perception {

/// Reads one `sensors:` list. Mounts name links of `model`, or "world"
/// (the only mount allowed when model is null).
/// @throws InputError as "<file>:<line>: <field>: <problem>".
SensorRig ReadSensorRig(const YamlReader& yaml, const YAML::Node& list,
                        const robot::Model* model);

/// Loads a rig file: a map with a `sensors:` list.
SensorRig LoadSensorRig(const std::filesystem::path& file, const robot::Model& model);

}  // namespace vigil::perception
