// The TexGen RVEs of tests/data/texgen as tows (needs rve_io: drivers tests only).
#pragma once

#include "core/rve.h"

#include <string>
#include <vector>

namespace rve::test {

// The tows of one TexGen folder ("plain_weave_2x2", "twill_2_2_4x4/clipped",
// ...): every yarn_<i>.stl in it, in order of i, one tow per file.
std::vector<Tow> read_texgen(const std::string& folder);

}  // namespace rve::test
