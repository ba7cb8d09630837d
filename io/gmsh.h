// Gmsh output (`repair --gmsh OUT.msh`): the tows' surface meshes for volume
// meshing, the step to a finite element model.
//
// OUT.msh, MSH 4.1 ASCII:
//   - one discrete surface entity per shell of each tow (entity tags 1, 2, ...
//     in tow order, then shell order: core/rve.h compute_shells), without
//     bounding curves or physical groups (so that Gmsh's volume mesh holds the
//     tetrahedra alone: a solver would want a section for surface elements);
//   - nodes: the vertices the triangles use (unused ones are left out),
//     tagged 1, 2, ... in tow order, then vertex order (vertex v of tow t in
//     the HDF5 output, and in its /constraints vertex pairs, is the node whose
//     tag is its rank there); coordinates in the shortest form that reads
//     back to the same double;
//   - elements: 3-node triangles (type 2), tagged 1, 2, ... in tow and
//     triangle order (triangle f of tow t in the HDF5 output is the element
//     whose tag is its rank there), each in its shell's block.
// OUT.geo beside it (OUT with .geo for .msh): merges OUT.msh and defines one
// volume per outward shell (its surface loop; a shell of negative signed
// volume, a cavity, is a hole in the outward shell of its tow that holds it,
// the smallest one where several nest: an exact inside test), one 3D
// physical group per tow (tag t + 1, named "tow<t>_<name>", the name's
// characters but ASCII letters, digits and '_' replaced by '_', so that it is
// also a valid Abaqus label). A tow with a reason in `no_volume` (an unusable
// input tow, written unchanged: an open or non-manifold surface bounds no
// volume) keeps its surfaces in OUT.msh but gets no volume and no group, a
// comment in OUT.geo says why, and its nodes are left out of OUT_ties.inp
// (they are in no volume, so in no deck; the file's header counts them):
// they still join their groups, so two tows tied through one stay tied.
// `gmsh -3 OUT.geo -o VOL.msh` then meshes every tow with tetrahedra, keeping
// the surface nodes and their tags (the tags being dense) and numbering the
// new ones after them; Gmsh 4.8 writes coordinates with 16 digits (14 in an
// Abaqus deck), so a coordinate may move there, and coincident vertices of
// two tows stay coincident nodes. `-format inp` writes an Abaqus or CalculiX
// deck (its element sets named as the physical groups).
// OUT_ties.inp beside it (OUT with _ties.inp for .msh): the ties as Abaqus /
// CalculiX *EQUATION data for that deck (*INCLUDE it in the model data):
// each group of coincident nodes, joined through the given vertex pairs (the
// constraints' vertex pairs and, after --resolve, the interfaces'), is tied
// to its smallest node, the three displacements of every other node equal to
// its (each node is dependent in one group at most, and the smallest never);
// a pair naming a vertex no triangle uses is left out (the file's header
// counts them).
//
// The files are written atomically (io/atomic_file.h); a path that names one
// of `protected_inputs` is refused.
#pragma once

#include "core/rve.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace rve::io {

// Why `msh_path` cannot be a Gmsh output ("" when it can): it must end in
// .msh, and its file name hold no double quote or control character (the
// .geo names it in a quoted string). The CLI and the batch job file check it
// before anything runs.
std::string gmsh_path_problem(const std::string& msh_path);

// The .geo and _ties.inp paths beside an .msh path.
std::string gmsh_geo_path_for(const std::string& msh_path);
std::string gmsh_ties_path_for(const std::string& msh_path);

// A pair of coincident vertices of two tows: (tow a, vertex of a, tow b,
// vertex of b).
using VertexTie = std::array<int32_t, 4>;

// Writes `tows` and `ties` as described above. Throws rve::Error (naming the
// file, and the tow and element where one is at fault) when
// gmsh_path_problem(msh_path) says why, a triangle index is out of range, a
// coordinate is not finite, there is no triangle at all, a tie names a tow or
// vertex out of range, or a write fails. The three files are renamed into
// place one after the other once all three are written: a failure before
// the renames leaves the old ones (if any) as they were.
void write_gmsh(const std::string& msh_path, const std::vector<Tow>& tows, const std::vector<VertexTie>& ties = {},
                const std::vector<std::string>& protected_inputs = {},
                const std::vector<std::string>& no_volume = {});

}  // namespace rve::io
