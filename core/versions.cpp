#include "core/versions.h"

#include "core/types.h"

#include <CGAL/version_macros.h>

namespace rve {

std::string core_library_versions() {
  return std::string("CGAL ") + CGAL_VERSION_STR + ", Eigen " + std::to_string(EIGEN_WORLD_VERSION) + "." +
         std::to_string(EIGEN_MAJOR_VERSION) + "." + std::to_string(EIGEN_MINOR_VERSION);
}

}  // namespace rve
