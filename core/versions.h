// The versions of the libraries each module was built with, for the CLI's
// --verbose start line and bug reports ("CGAL 5.5.1, Eigen 3.4.0").
#pragma once

#include <string>

namespace rve {

// CGAL and Eigen (headers: the versions compiled in).
std::string core_library_versions();

}  // namespace rve
