// Intersection curves in HDF5 (`/curves`), for `detect --curves` and for the
// repaired RVE (format version 2).
//
// Layout of /curves (C curves, P points, S segments):
//   @num_curves              int64
//   points         P x 3 f64  curve points, curve after curve, in curve order
//   curve_offsets  C+1 i64    curve c owns points [offsets[c], offsets[c+1])
//   curve_tows     C x 2 i32  the tow pair (a < b) of each curve
//   curve_closed   C   i8     1: closed (the last point joins the first)
//   curve_length   C   f64
//   segments       S x 2 i32  point index pairs, every curve edge (closed
//                             curves include the closing edge), for XDMF
//                             Polyline display
#pragma once

#include "core/curves.h"
#include "io/h5_handle.h"
#include "io/xdmf.h"

#include <string>
#include <vector>

namespace rve::io {

// Writes /curves into `file` and returns its XDMF grid (one Polyline grid
// named "curves"; none when there are no curves).
std::vector<XdmfGrid> write_curves_group(H5File& file, const std::vector<PairCurves>& pairs);

// A standalone curves file: `path` (.h5) with /curves only, and its .xmf
// beside it, both written atomically.
void write_curves_file(const std::string& path, const std::vector<PairCurves>& pairs,
                       const std::vector<std::string>& protected_inputs = {});

}  // namespace rve::io
