#include "io/xdmf.h"

#include "io/h5_store.h"
#include "io/mesh_codecs.h"

#include <filesystem>

namespace rve::io {

std::string xml_escape(const std::string& raw) {
  // (XML 1.0 takes no C0 control but tab, newline and carriage return, and
  // those three are kept as character references; invalid UTF-8 is U+FFFD.)
  const std::string text = detail::valid_utf8(raw);
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    if (c == '\t' || c == '\n' || c == '\r') {
      out += c == '\t' ? "&#9;" : c == '\n' ? "&#10;" : "&#13;";
      continue;
    }
    if (static_cast<unsigned char>(c) < 0x20) {
      out += "\xEF\xBF\xBD";
      continue;
    }
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c; break;
    }
  }
  return out;
}

std::string xdmf_name_problem(const std::string& h5_path) {
  const std::string name = std::filesystem::path(h5_path).filename().string();
  for (const char c : name) {
    if (c == ':' || c == '|') {
      return std::string("the .xmf beside it names it as FILE:/dataset, which XDMF readers split at ") +
             (c == ':' ? "':'" : "'|'") + ": choose a file name without it";
    }
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7F) {
      return "a file name with a control character cannot be named in the .xmf beside it (XML)";
    }
  }
  if (!detail::is_valid_utf8(name)) return "a file name that is not valid UTF-8 cannot be named in the .xmf beside it (XML)";
  return {};
}

std::vector<XdmfGrid> xdmf_tow_grids(const Rve& rve) {
  std::vector<XdmfGrid> grids;
  grids.reserve(rve.tows.size());
  for (size_t i = 0; i < rve.tows.size(); ++i) {
    const Tow& t = rve.tows[i];
    if (t.triangles.empty() || t.vertices.empty()) continue;
    const std::string group = tow_group_path(i, rve.tows.size());
    grids.push_back({.name = t.name,
                     .topology_type = "Triangle",
                     .nodes_per_element = 3,
                     .num_elements = t.triangles.size(),
                     .topology_dataset = group + "/triangles",
                     .num_points = t.vertices.size(),
                     .geometry_dataset = group + "/vertices"});
  }
  return grids;
}

std::string xdmf_document(const std::string& h5_file_name, const std::vector<XdmfGrid>& grids) {
  const std::string file = xml_escape(h5_file_name);
  std::string x;
  x += "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n";
  x += "<Xdmf xmlns:xi=\"http://www.w3.org/2001/XInclude\" Version=\"3.0\">\n";
  x += "  <Domain>\n";
  x += "    <Grid Name=\"rve\" GridType=\"Collection\" CollectionType=\"Spatial\">\n";
  for (const XdmfGrid& g : grids) {
    const std::string ne = std::to_string(g.num_elements);
    const std::string npe = std::to_string(g.nodes_per_element);
    const std::string np = std::to_string(g.num_points);
    x += "      <Grid Name=\"" + xml_escape(g.name) + "\" GridType=\"Uniform\">\n";
    x += "        <Topology TopologyType=\"" + xml_escape(g.topology_type) +
         "\" NumberOfElements=\"" + ne + "\"";
    if (g.topology_type != "Triangle") x += " NodesPerElement=\"" + npe + "\"";
    x += ">\n";
    x += "          <DataItem Dimensions=\"" + ne + " " + npe +
         "\" NumberType=\"Int\" Precision=\"4\" Format=\"HDF\">" + file + ":" +
         xml_escape(g.topology_dataset) + "</DataItem>\n";
    x += "        </Topology>\n";
    x += "        <Geometry GeometryType=\"XYZ\">\n";
    x += "          <DataItem Dimensions=\"" + np +
         " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" + file + ":" +
         xml_escape(g.geometry_dataset) + "</DataItem>\n";
    x += "        </Geometry>\n";
    x += "      </Grid>\n";
  }
  x += "    </Grid>\n";
  x += "  </Domain>\n";
  x += "</Xdmf>\n";
  return x;
}

std::string xdmf_for_rve(const Rve& rve, const std::string& h5_file_name,
                         const std::vector<XdmfGrid>& extra) {
  std::vector<XdmfGrid> grids = xdmf_tow_grids(rve);
  grids.insert(grids.end(), extra.begin(), extra.end());
  return xdmf_document(h5_file_name, grids);
}

}  // namespace rve::io
