#pragma once
// Helpers shared by Vigil's tests: temporary folders, files, and checking the
// message of a thrown exception.

#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <Eigen/Core>
#include <gtest/gtest.h>

namespace vigil::testing {

/// A fresh folder under the system temp dir, removed with everything in it.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() /
            ("vigil_test_" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

  /// Writes `text` to `name` (creating sub-folders) and returns the path.
  std::filesystem::path Write(const std::string& name, const std::string& text) const {
    const std::filesystem::path file = path_ / name;
    std::filesystem::create_directories(file.parent_path());
    std::ofstream(file, std::ios::binary) << text;
    return file;
  }

 private:
  std::filesystem::path path_;
};

/// `text` with the first `from` replaced by `to`; fails the test if absent.
inline std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "'" << from << "' not in the text";
  if (at == std::string::npos) return text;
  return text.replace(at, from.size(), to);
}

/// Central finite differences (step 1e-6) of a vector function of x, column
/// by column.
template <typename F>
Eigen::MatrixXd NumericJacobian(const Eigen::VectorXd& x, F f) {
  constexpr double kStep = 1e-6;
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd J(f0.size(), x.size());
  for (int i = 0; i < x.size(); ++i) {
    Eigen::VectorXd plus = x, minus = x;
    plus[i] += kStep;
    minus[i] -= kStep;
    J.col(i) = (f(plus) - f(minus)) / (2 * kStep);
  }
  return J;
}

inline std::string ReadFile(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace vigil::testing

/// Expects `statement` to throw `exception_type` whose what() contains every
/// one of the given substrings.
#define VIGIL_EXPECT_THROWS_MESSAGE(statement, exception_type, ...)          \
  do {                                                                       \
    try {                                                                    \
      statement;                                                             \
      ADD_FAILURE() << "expected " #exception_type " from " #statement;      \
    } catch (const exception_type& e) {                                      \
      for (const std::string& part : {__VA_ARGS__}) {                        \
        EXPECT_NE(std::string(e.what()).find(part), std::string::npos)       \
            << "message: \"" << e.what() << "\"\nmissing: \"" << part << "\""; \
      }                                                                      \
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos)         \
          << "message is not one line: " << e.what();                        \
    }                                                                        \
  } while (false)
