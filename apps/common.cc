#include <cerrno>
#include <cstdlib>
#include <sstream>

#include "apps/commands.h"
#include "robot/errors.h"

namespace vigil::apps {

std::string DataPath(const std::string& relative) {
  return std::string(VIGIL_DATA_DIR) + "/" + relative;
}

std::string DefaultRobotPath() { return DataPath("robots/omni_iiwa14/omni_iiwa14.yaml"); }

std::string DefaultRigPath() { return DataPath("sensors/omni_iiwa14_rig.yaml"); }

Eigen::VectorXd ParseNumberList(const std::string& text, const std::string& arg) {
  if (!text.empty() && text.back() == ',') {
    throw InputError(arg + ": '" + text + "' ends with a comma");
  }
  std::vector<double> values;
  std::istringstream items(text);
  for (std::string item; std::getline(items, item, ',');) {
    const char* begin = item.c_str();
    char* end = nullptr;
    errno = 0;
    const double value = std::strtod(begin, &end);
    while (end && *end == ' ') ++end;
    if (item.empty() || end == begin || *end != '\0' || errno == ERANGE) {
      throw InputError(arg + ": '" + item + "' (item " +
                       std::to_string(values.size() + 1) + ") is not a number");
    }
    values.push_back(value);
  }
  if (values.empty()) throw InputError(arg + ": expected a comma-separated list of numbers");
  return Eigen::Map<const Eigen::VectorXd>(values.data(),
                                           static_cast<Eigen::Index>(values.size()));
}

}  // namespace vigil::apps
