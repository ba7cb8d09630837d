// CGAL oracle for detection: the intersection curves of two tow surfaces as
// CGAL's PMP::surface_intersection gives them, with the figures detection's
// PairCurves can be compared with.
//
// CGAL-free header; tests/common/cgal_intersection.cpp does the CGAL work on
// CGAL::Surface_mesh<Epick::Point_3> copies of the tows.
//
// CGAL's conventions, which the figures below undo or expose:
//   - its polylines break wherever a point is not of degree 2 and may start
//     anywhere on a loop, so one closed curve can come back as several
//     polylines; `closed_loops` counts the loops after joining them end to end
//     (exact point equality first, then within 1e-12 x the diagonal of the two
//     tows' common box);
//   - it returns touching contacts (a vertex on a face, an edge on an edge,
//     coplanar faces) as polylines too; those of zero length are counted in
//     `zero_length_polylines` and left out of the joining;
//   - it throws on input it cannot handle; the exception is caught and its
//     text returned in `error`. (It may also crash on coplanar cut faces and
//     zero-area triangles, see ../shared/NOTES.md: do not call it on the
//     clipped TexGen sets.)
//
// Thread-safety: reentrant (no shared state); each call copies its tows.
#pragma once

#include "core/rve.h"
#include "core/types.h"

#include <cstdint>
#include <string>
#include <vector>

namespace rve::test {

struct CgalIntersection {
  std::string error;   // empty on success; else why CGAL gave no answer (its exception, or a
                       // tow that is not a valid Surface_mesh)
  std::vector<std::vector<Vec3>> polylines;  // as CGAL returned them, in its order
  double length = 0;   // total length of all polylines (sum of segment lengths)
  int64_t zero_length_polylines = 0;  // polylines of length 0 (single points: contacts)
  int64_t chains = 0;        // connected chains after joining the non-zero polylines end to end
  int64_t closed_loops = 0;  // chains that close (every joined endpoint of degree 2)
  int64_t open_chains = 0;   // chains with a free end (an endpoint of degree 1)
  int64_t branch_points = 0;  // joined endpoints where 3 or more polylines meet
  double seconds = 0;        // time spent in PMP::surface_intersection alone

  bool ok() const { return error.empty(); }
};

// Intersects the surfaces of `a` and `b` with PMP::surface_intersection.
// Preconditions (else `error` says which tow and triangle): every triangle's
// indices in [0, #V) and distinct, and the triangles form a valid
// CGAL::Surface_mesh (each oriented edge used at most once).
CgalIntersection cgal_surface_intersection(const Tow& a, const Tow& b);

// The joining step alone, on polylines given by their points: exposed so the
// convention can be tested on constructed polylines. `tolerance` is absolute.
// Fills every field above except `error`, `seconds` and `polylines`.
void summarize_polylines(const std::vector<std::vector<Vec3>>& polylines, double tolerance,
                         CgalIntersection& out);

}  // namespace rve::test
