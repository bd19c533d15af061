#pragma once
// The readers behind OpenRecording(), one per format (internal to perception).

#include <filesystem>
#include <memory>

#include "perception/recording.h"

namespace vigil::perception {

std::unique_ptr<RecordingReader> OpenFolderRecording(const std::filesystem::path& folder,
                                                     const robot::Model* model);
std::unique_ptr<RecordingReader> OpenPcdRecording(const std::filesystem::path& file,
                                                  const robot::Model* model,
                                                  const RecordingOptions& options);
std::unique_ptr<RecordingReader> OpenBagRecording(const std::filesystem::path& file,
                                                  const robot::Model* model,
                                                  const RecordingOptions& options);

/// Fits pinhole intrinsics to an organised cloud: pixel (u, v) of point
/// (x, y, z) obeys u = fx·x/z + cx, v = fy·y/z + cy, solved by least squares.
/// `points` is row-major, width × height, NaN where there is no return.
/// @throws InputError naming `what` when fewer than 100 points are valid or
/// the fit leaves residuals above half a pixel.
PinholeIntrinsics FitIntrinsics(const std::vector<Eigen::Vector3f>& points, int width,
                                int height, const std::string& what);

}  // namespace vigil::perception
