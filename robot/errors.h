#pragma once
/// @file
/// Vigil's error tiers (see STYLE.md): InputError for bad user input, and
/// VIGIL_DEMAND for broken internal invariants.

#include <stdexcept>
#include <string>

namespace vigil {

/// Bad user input: a file, config, recording or argument that Vigil cannot
/// use. what() is a single line of the form "<where>: <problem>", where
/// <where> names the file (and line or field) or the argument. The CLI prints
/// it on stderr and exits non-zero.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace internal {
[[noreturn]] void AbortOnFailedDemand(const char* condition, const char* file,
                                      int line, const std::string& message);
}  // namespace internal

}  // namespace vigil

/// Tier 2: an always-on check of an internal invariant (a programming error
/// in the caller, not bad input). Aborts with the condition and message.
#define VIGIL_DEMAND(condition, message)                                  \
  do {                                                                    \
    if (!(condition)) {                                                   \
      ::vigil::internal::AbortOnFailedDemand(#condition, __FILE__,        \
                                             __LINE__, (message));        \
    }                                                                     \
  } while (false)
