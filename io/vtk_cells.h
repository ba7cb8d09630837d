// Internal: VTK cells as triangles, shared by the legacy reader (io/vtk.cpp)
// and the XML reader (io/vtk_xml.cpp). Cell types as in vtkCellType.h.
// Thread-safety: reentrant.
#pragma once

#include "core/types.h"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace rve::io::detail {

// The name of a VTK cell type this reader knows ("triangle", "tetrahedron",
// ...); nullptr for any other.
const char* vtk_cell_type_name(int64_t type);

enum class VtkCell : uint8_t {
  kTriangles,    // appended as triangles
  kSkipped,      // a vertex or line cell (types 1-4): not a surface, left out
  kBadCount,     // a surface cell with the wrong number of points
  kUnsupported,  // a volume, higher-order or unknown cell
};

// Appends cell `ids` of VTK type `type` to `out`: a triangle (5); a strip
// (6, every other triangle turned, so all keep the strip's orientation); a
// polygon (7) as a fan from its first point; a pixel (8, corners 0 1 3 2
// around) or a quad (9) as two triangles. Nothing is appended unless the
// result is kTriangles. The indices are the caller's to check.
VtkCell vtk_cell_triangles(int64_t type, std::span<const int64_t> ids, std::vector<Tri>& out);

// The message for a cell that is not kTriangles or kSkipped: "a quad of 3
// points", "a tetrahedron cell (VTK type 10): rverepair reads surface meshes
// (...)". `what` names the cell as its section does ("polygon", "triangle
// strip"; nullptr: by its type).
std::string vtk_cell_message(int64_t type, size_t points, VtkCell outcome, const char* what = nullptr);

}  // namespace rve::io::detail
