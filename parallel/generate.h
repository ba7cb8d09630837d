// Parallel generation of a whole textile RVE (core/generator.h), one TBB task
// per tow.
//
// Output is identical at any thread count: each tow is a pure function of the
// parameters and goes to its own slot.
//
// Thread-safety: reentrant; runs on the calling thread's TBB arena and obeys
// tbb::global_control.
#pragma once

#include "core/generator.h"
#include "core/rve.h"

namespace rve::parallel {

// Every tow of `p` in order, with domain = weave_domain(p), periodic in x and
// y, units "mm" and provenance parameters = format_params(p). Throws
// rve::Error as generate_tow does (the first failing tow by index).
Rve generate_rve(const WeaveParams& p);

}  // namespace rve::parallel
