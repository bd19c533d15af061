#pragma once
/// @file
/// The obstacle map as an OctoMap octree, for octovis and OctoMap tools.
/// Cells are OctoMap leaves at the map's resolution (the grid is aligned to
/// OctoMap's keys). `.ot` files hold a ColorOcTree that tells occupied
/// (measured, red) from occluded (rose) obstacle nodes and marks free cells
/// free; `.bt` files hold the plain occupancy (obstacle nodes occupied, free
/// cells free).

#include <filesystem>

#include "fusion/fuse.h"

namespace vigil::fusion {

/// Writes `map` to `file`: ColorOcTree for ".ot", OcTree for ".bt".
/// @throws InputError for another extension or a file that cannot be written.
void WriteOctree(const ObstacleMap& map, const std::filesystem::path& file);

/// A coverage entry for a cell that is not monitored.
inline constexpr std::uint8_t kNotMonitored = 255;

/// Writes the sensor coverage of a grid as a ColorOcTree (`.ot`): every
/// monitored cell an occupied node coloured by how many sensors see it
/// free or occupied: none red, one yellow, two or more green (open it in
/// octovis to find a rig's blind spots). `coverage` holds a count per cell
/// or kNotMonitored.
/// @throws InputError for another extension or a file that cannot be written.
void WriteCoverageOctree(const kernels::VoxelGrid& grid, const std::vector<std::uint8_t>& coverage,
                         const std::filesystem::path& file);

}  // namespace vigil::fusion
