// The HDF5 library's version as loaded at run time ("HDF5 1.10.8").
#pragma once

#include <string>

namespace rve::io {

std::string library_versions();

}  // namespace rve::io
