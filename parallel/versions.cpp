#include "parallel/versions.h"

#include <embree3/rtcore_config.h>
#include <oneapi/tbb/version.h>

namespace rve::parallel {

std::string library_versions() { return std::string("TBB ") + TBB_runtime_version() + ", Embree " RTC_VERSION_STRING; }

}  // namespace rve::parallel
