// XDMF 3 companion files: a small XML document that lets ParaView ("XDMF
// Reader" / "Xdmf3 Reader") open the meshes of an RVE HDF5 file, which it
// references by relative file name, so the .h5/.xmf pair can be moved together.
//
// Layout of the document:
//   <Xdmf Version="3.0"><Domain>
//     <Grid Name="rve" GridType="Collection" CollectionType="Spatial">
//       <Grid Name="<tow name>" GridType="Uniform">          one per non-empty tow
//         <Topology TopologyType="Triangle" NumberOfElements="M">
//           <DataItem Dimensions="M 3" NumberType="Int" Precision="4" Format="HDF">
//             file.h5:/tows/000000/triangles</DataItem></Topology>
//         <Geometry GeometryType="XYZ">
//           <DataItem Dimensions="N 3" NumberType="Float" Precision="8" Format="HDF">
//             file.h5:/tows/000000/vertices</DataItem></Geometry>
//       </Grid> ...
//   </Grid></Domain></Xdmf>
// Tows without triangles or vertices get no grid (ParaView rejects empty
// HDF data items). Names and file names are XML-escaped.
//
// Pure functions of their arguments; thread-safe.
#pragma once

#include "core/rve.h"

#include <cstdint>
#include <string>
#include <vector>

namespace rve::io {

// One Uniform grid: a connectivity dataset (num_elements by nodes_per_element,
// int32, 0-based) over a point dataset (num_points by 3, float64), both in the
// referenced HDF5 file.
struct XdmfGrid {
  std::string name;                    // shown by ParaView as the block name
  std::string topology_type = "Triangle";  // XDMF TopologyType: "Triangle", "Polyline", ...
  uint32_t nodes_per_element = 3;      // 3 for Triangle, 2 for Polyline segments
  uint64_t num_elements = 0;
  std::string topology_dataset;        // HDF5 path, e.g. "/tows/000000/triangles"
  uint64_t num_points = 0;
  std::string geometry_dataset;        // HDF5 path, e.g. "/tows/000000/vertices"
};

// The Triangle grids of the tows of `rve` as write_rve_hdf5 stores them
// (empty tows left out), in tow order.
std::vector<XdmfGrid> xdmf_tow_grids(const Rve& rve);

// The XDMF document for `grids`, which reference datasets of `h5_file_name`
// (a name relative to the .xmf, normally just the .h5's file name).
std::string xdmf_document(const std::string& h5_file_name, const std::vector<XdmfGrid>& grids);

// xdmf_document of the tow grids followed by `extra` grids (curves, ...).
std::string xdmf_for_rve(const Rve& rve, const std::string& h5_file_name,
                         const std::vector<XdmfGrid>& extra = {});

// "a<b&c" -> "a&lt;b&amp;c"; also escapes '>', '"' and '\''.
std::string xml_escape(const std::string& text);

// Why the .xmf beside `h5_path` could not name it ("" when it can): the XDMF
// names the data as "<file name>:/dataset", and readers split that at the
// first ':' (and Xdmf3's at every '|'), and XML holds no control character
// or invalid UTF-8. The CLI refuses such an output name before it runs.
std::string xdmf_name_problem(const std::string& h5_path);

}  // namespace rve::io
