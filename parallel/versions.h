// The versions of the parallel module's libraries: oneTBB as loaded at run
// time, Embree as compiled in ("TBB 2021.8.0, Embree 3.13.5").
#pragma once

#include <string>

namespace rve::parallel {

std::string library_versions();

}  // namespace rve::parallel
