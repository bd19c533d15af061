#pragma once
// Shared by the libFuzzer harnesses (fuzz/README.md): each writes its input
// to files in a scratch folder of its own (Vigil's readers take paths) and
// runs one reader on them. Bad input must end in vigil::InputError; any
// other exception, a crash, a sanitizer report, a hang or a giant
// allocation is a finding.

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

namespace vigil::fuzz {

/// The harness's scratch folder (one per process).
inline const std::filesystem::path& Scratch() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d =
        std::filesystem::temp_directory_path() / ("vigil_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

inline std::filesystem::path WriteFile(const std::string& name, std::string_view bytes) {
  const std::filesystem::path file = Scratch() / name;
  std::ofstream(file, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return file;
}

/// Splits an input at the first "\n--8<--\n": the harnesses that need two
/// files (a manifest and its CSV, a robot YAML and its URDF) take both from
/// one input.
inline std::pair<std::string_view, std::string_view> Split(const std::uint8_t* data, size_t size) {
  const std::string_view all(reinterpret_cast<const char*>(data), size);
  constexpr std::string_view kCut = "\n--8<--\n";
  const size_t at = all.find(kCut);
  if (at == std::string_view::npos) return {all, {}};
  return {all.substr(0, at), all.substr(at + kCut.size())};
}

}  // namespace vigil::fuzz
