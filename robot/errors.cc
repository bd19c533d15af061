#include "robot/errors.h"

#include <cstdio>
#include <cstdlib>

namespace vigil::internal {

void AbortOnFailedDemand(const char* condition, const char* file, int line,
                         const std::string& message) {
  std::fprintf(stderr, "vigil: internal error at %s:%d: %s (failed: %s)\n",
               file, line, message.c_str(), condition);
  std::abort();
}

}  // namespace vigil::internal
