#include "io/vtk_cells.h"

namespace rve::io::detail {

const char* vtk_cell_type_name(int64_t type) {
  switch (type) {
    case 0: return "empty";
    case 1: return "vertex";
    case 2: return "poly-vertex";
    case 3: return "line";
    case 4: return "poly-line";
    case 5: return "triangle";
    case 6: return "triangle strip";
    case 7: return "polygon";
    case 8: return "pixel";
    case 9: return "quad";
    case 10: return "tetrahedron";
    case 11: return "voxel";
    case 12: return "hexahedron";
    case 13: return "wedge";
    case 14: return "pyramid";
    case 21: return "quadratic edge";
    case 22: return "quadratic triangle";
    case 23: return "quadratic quad";
    case 24: return "quadratic tetrahedron";
    case 25: return "quadratic hexahedron";
    case 42: return "polyhedron";
    default: return nullptr;
  }
}

VtkCell vtk_cell_triangles(int64_t type, std::span<const int64_t> ids, std::vector<Tri>& out) {
  const size_t k = ids.size();
  auto id = [&](size_t j) { return static_cast<int32_t>(ids[j]); };
  switch (type) {
    case 0:  // VTK_EMPTY_CELL
    case 1:
    case 2:
    case 3:
    case 4: return VtkCell::kSkipped;
    case 5:
      if (k != 3) return VtkCell::kBadCount;
      out.push_back({id(0), id(1), id(2)});
      return VtkCell::kTriangles;
    case 6:
      if (k < 3) return VtkCell::kBadCount;
      for (size_t j = 0; j + 2 < k; ++j) {
        if (j % 2 == 0) out.push_back({id(j), id(j + 1), id(j + 2)});
        else out.push_back({id(j + 1), id(j), id(j + 2)});
      }
      return VtkCell::kTriangles;
    case 7:
      if (k < 3) return VtkCell::kBadCount;
      for (size_t j = 1; j + 1 < k; ++j) out.push_back({id(0), id(j), id(j + 1)});
      return VtkCell::kTriangles;
    case 8:
      if (k != 4) return VtkCell::kBadCount;
      out.push_back({id(0), id(1), id(3)});
      out.push_back({id(0), id(3), id(2)});
      return VtkCell::kTriangles;
    case 9:
      if (k != 4) return VtkCell::kBadCount;
      out.push_back({id(0), id(1), id(2)});
      out.push_back({id(0), id(2), id(3)});
      return VtkCell::kTriangles;
    default: return VtkCell::kUnsupported;
  }
}

std::string vtk_cell_message(int64_t type, size_t points, VtkCell outcome, const char* what) {
  const char* name = vtk_cell_type_name(type);
  if (outcome == VtkCell::kBadCount) {
    return std::string("a ") + (what ? what : name ? name : "cell") + " of " + std::to_string(points) + " points";
  }
  return (name ? "a " + std::string(name) + " cell (VTK type " + std::to_string(type) + ")"
               : "a cell of VTK type " + std::to_string(type)) +
         ": rverepair reads surface meshes (triangles, strips, polygons, quads)";
}

}  // namespace rve::io::detail
