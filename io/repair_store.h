// The repaired RVE in HDF5: format version 2 of the RVE layout (io/h5_store.h
// describes version 1), written by `rverepair repair`.
//
// ===========================================================================
// RVE HDF5 format, version 2 = version 1 plus
// ===========================================================================
// /rve @format_version        int32 scalar, 2
// /tows/<i>                   as in version 1 (vertices, triangles, @name), the
//                             repaired tow, plus
//   parent_triangle           int32 [M]: the input triangle each output triangle
//                             came from (original vertices keep their indices;
//                             new vertices come after them); with source_tow, a
//                             triangle of the input tow source_tow[f]
//   source_tow                int32 [M], optional (written for tows changed by
//                             `repair --resolve`): the tow each output triangle
//                             came from: the tow itself, or the winner whose
//                             surface it borrowed (reversed), so parent_triangle
//                             is in [0, input_triangles of that tow)
//   source_vertex             int32 [N], optional: the input vertex each output
//                             vertex is, -1 for a new (curve) vertex; written
//                             when the quality stage renumbered the vertices
//                             (a free vertex snapped into a curve vertex is
//                             gone, the others keep their order) or `--resolve`
//                             changed the tow (a vertex borrowed from a winner
//                             is -1 too)
//   @input_triangles          int64 scalar: the input tow's triangle count, so
//                             every parent is in [0, input_triangles)
//   @repair_status            string scalar: "repaired", "untouched" (no usable
//                             pair touches it), "refused" (self-intersecting)
//                             or "failed" (the tow is the input, unchanged)
//   @resolve_status           string scalar, optional (with /interfaces):
//                             "resolved" (it gave up its overlap with the tows
//                             that outrank it, or no tow outranks it),
//                             "left_out" (a refused tow, @repair_status
//                             "refused": it took no part, written as it is), or
//                             the failure (core/resolve.h resolve_status_name):
//                             the tow is then the repaired, unresolved mesh
// /curves                     the detection curves (io/curves_store.h)
// /constraints                group
//   @num_pairs                int64 scalar
//   /constraints/<a>_<b>      one group per repaired tow pair a < b, named by
//                             the two tow group names ("000003_000012"), so
//                             name order is pair order
//     @tow_a, @tow_b          int32 scalars
//     @unshared_a, @unshared_b  int64 scalars (core/constraints.h)
//     vertex_pairs            int32 K x 2: (vertex of a, vertex of b), the same
//                             coordinates bit for bit; sorted
//     chain_closed            int8 [C]: 1 for a closed curve
//     chain_offsets_a         int64 [C+1]: curve c is chain_a[off[c] .. off[c+1])
//     chain_a                 int32: vertex indices of tow a along the curves
//     chain_offsets_b, chain_b  the same on tow b (the lengths may differ from
//                             a's: crossings with curves of other pairs, see
//                             core/constraints.h)
//                             After `--resolve`, the indices are those of the
//                             output meshes; vertices a resolved tow no longer
//                             has are left out of vertex_pairs and the chains.
// /interfaces                 group, optional: written by `repair --resolve`
//   @mode                     string scalar: "priority" or "split"
//   @num_pairs                int64 scalar
//   /interfaces/<a>_<b>       one group per resolved pair (a < b, named as the
//                             constraint groups): the loser gave up its overlap
//                             with the winner and took the winner's surface
//                             there (split: moved halfway first, on both), so
//                             the two tows touch along it
//     @winner, @loser         int32 scalars (a and b in some order)
//     vertex_pairs            int32 K x 2: (winner vertex, loser vertex), the
//                             same coordinates bit for bit; sorted. The tie
//                             constraints of an FE model.
//     triangle_pairs          int32 F x 2: (winner triangle, loser triangle),
//                             the loser's the winner's reversed; sorted. The
//                             tie's facets. Optional on reading (files of
//                             versions before 0.3.0 lack it).
// /report                     string dataset (scalar, fixed length, UTF-8): the
//                             detection and repair report as JSON, without
//                             timings (so the file does not depend on them)
// XDMF beside it: the tows' Triangle grids and the curves' Polyline grid.
// No time stamps, fixed library version bounds: the same data gives the same
// bytes.
// ===========================================================================
//
// Thread safety: see io/h5_handle.h (one thread at a time in the process).
#pragma once

#include "core/constraints.h"
#include "core/curves.h"
#include "core/rve.h"
#include "io/h5_store.h"

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace rve::io {

inline constexpr int32_t kRepairedFormatVersion = 2;

// One resolved pair of /interfaces.
struct TieInterface {
  int32_t winner = -1, loser = -1;
  std::vector<std::array<int32_t, 2>> vertex_pairs;  // (winner vertex, loser vertex), sorted
  // (winner triangle, loser triangle): the loser's is the winner's borrowed
  // reversed (the tie's facets); sorted. Empty in files written before 0.3.
  std::vector<std::array<int32_t, 2>> triangle_pairs;
};

struct RepairedRve {
  Rve rve;  // the output tows, domain, units, provenance
  std::vector<std::vector<int32_t>> parent_triangle;  // #tows; each #triangles of its tow
  std::vector<std::vector<int32_t>> source_vertex;    // empty, or #tows; each empty (not
                                                      // written) or #vertices of its tow
  std::vector<int64_t> input_triangles;               // #tows
  std::vector<std::string> repair_status;             // #tows
  std::vector<PairConstraints> constraints;           // sorted by (tow_a, tow_b)
  std::string report_json;                            // may be empty
  // Overlap resolution (`repair --resolve`); all empty without it.
  std::vector<std::vector<int32_t>> source_tow;       // empty, or #tows; each empty or #triangles
  std::string resolve_mode;                           // empty: no /interfaces group
  std::vector<std::string> resolve_status;            // empty, or #tows (needs resolve_mode)
  std::vector<TieInterface> interfaces;               // sorted by (min, max) tow
};

// The /curves group as stored (io/curves_store.h).
struct StoredCurves {
  std::vector<Vec3> points;
  std::vector<int64_t> curve_offsets;  // #curves + 1
  std::vector<std::array<int32_t, 2>> curve_tows;
  std::vector<int8_t> curve_closed;
};

// Writes `r` and the curves of `pairs` to `path` in format version 2,
// atomically, with its .xmf (options.write_xdmf). Throws rve::Error (nothing
// written) when a tow is invalid (io/h5_store.h validate_tow), the per-tow
// vectors do not match the tows, a parent index is out of range, a
// constraint names a tow or vertex out of range, or the path is protected.
// `late_report`, when set, gives /report in place of r.report_json: it is
// called once, after every other object is written, so that a caller can
// compute the report while the file is written.
void write_repaired_hdf5(const std::string& path, const RepairedRve& r,
                         const std::vector<PairCurves>& pairs, const H5WriteOptions& options = {},
                         const std::vector<std::string>& protected_inputs = {},
                         const std::function<std::string()>& late_report = {});

// Reads a version 2 file back (every value bit for bit). Throws rve::Error
// naming the file and object when anything of the format is missing,
// misshaped or out of range.
RepairedRve read_repaired_hdf5(const std::string& path);

// Reads /curves of a file written by write_curves_group.
StoredCurves read_curves_group(const H5File& file);

// The RVE (tows, domain, units, provenance) of a version 1 or version 2 file.
Rve read_rve_any_hdf5(const std::string& path);

}  // namespace rve::io
