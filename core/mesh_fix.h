// Safe repairs of one tow's mesh, applied only on request (`--fix`); each
// returns what it changed so that nothing is silent.
//
// "Safe" means the surface keeps its vertices' coordinates bit for bit and its
// geometry: triangles change only their orientation or are dropped as exact
// repeats; vertices are dropped only when no triangle uses them. Nothing here
// closes holes, removes zero-area triangles or resolves non-manifold edges;
// those are reported by validate_tow and left alone.
//
// Orientation (fix_orientation):
//   A patch is a maximal set of triangles connected through manifold edges
//   (valence 2; see core/edge_map.h). Each patch is made consistent by a
//   breadth-first walk from its smallest triangle, which keeps its
//   orientation; a neighbour that disagrees with an already visited triangle
//   marks a conflicting edge (a non-orientable patch such as a Moebius
//   strip), which is counted and left as it is. Then every patch whose signed
//   volume (from the centre of the tow's box) is < 0 is flipped whole, but
//   for a cavity (a closed tow's patch lying inside its other patches,
//   validate_tow's cavity_shells), which is kept. For a
//   closed manifold tow the patches are its shells; patches of a non-manifold
//   shell are oriented one by one. A flip turns (a, b, c) into (a, c, b).
// Duplicates (remove_duplicate_triangles): triangles whose vertex set equals
//   that of an earlier triangle (either orientation) are removed; the first
//   is kept; the order of the others is kept.
// Unreferenced vertices (remove_unreferenced_vertices): removed; the others
//   keep their order and bits, and triangles are renumbered.
//
// Preconditions: every index in [0, #V) (else rve::Error naming the tow and
// triangle); volumes need finite coordinates (a patch with a non-finite
// vertex is never flipped outward).
// Thread-safety: reentrant; distinct tows may be fixed at once.
#pragma once

#include "core/rve.h"

#include <cstdint>
#include <vector>

namespace rve {

struct FixOptions {
  bool orient = true;               // consistent, then outward orientation
  bool remove_duplicates = true;    // drop later copies of a triangle
  bool remove_unreferenced = true;  // drop vertices no triangle uses
};

struct FixReport {
  // Orientation.
  int64_t patches = 0;                 // orientation patches found
  int64_t triangles_flipped = 0;       // triangles whose orientation changed (net)
  int64_t consistency_flips = 0;       // triangles flipped to agree with their patch's seed
  int64_t patches_flipped_outward = 0; // patches turned whole because their volume was < 0
  int64_t cavities_kept = 0;           // patches with volume < 0 inside the others (closed tow): kept
  int64_t conflicting_edges = 0;       // manifold edges left inconsistent (non-orientable)
  // Duplicates.
  int64_t duplicate_triangles_removed = 0;
  std::vector<int32_t> triangle_map;   // old triangle -> new index or -1; empty if none removed
  // Unreferenced vertices.
  int64_t unreferenced_vertices_removed = 0;
  std::vector<int32_t> vertex_map;     // old vertex -> new index or -1; empty if none removed

  bool changed() const {
    return triangles_flipped + duplicate_triangles_removed + unreferenced_vertices_removed > 0;
  }
  // Adds the counts of `other` (a later step) to this report; maps are composed.
  void merge(const FixReport& other);
};

// Orients every patch consistently, then outward (see above).
FixReport fix_orientation(Tow& tow);

// Removes later copies of triangles (see above).
FixReport remove_duplicate_triangles(Tow& tow);

// Removes vertices no triangle uses (see above).
FixReport remove_unreferenced_vertices(Tow& tow);

// The selected fixes in the order duplicates, orientation, unreferenced
// vertices (duplicates first: an opposite copy makes its edges non-manifold
// and would split the orientation patches).
FixReport fix_mesh(Tow& tow, const FixOptions& options = {});

}  // namespace rve
