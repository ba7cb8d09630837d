#include "io/curves_store.h"

#include "core/error.h"
#include "io/atomic_file.h"
#include "io/h5_store.h"

#include <filesystem>

namespace rve::io {

std::vector<XdmfGrid> write_curves_group(H5File& file, const std::vector<PairCurves>& pairs) {
  std::vector<double> points;
  std::vector<int64_t> offsets = {0};
  std::vector<int32_t> tows, segments;
  std::vector<int8_t> closed;
  std::vector<double> length;
  for (const PairCurves& pc : pairs) {
    for (const Curve& c : pc.curves) {
      const int32_t first = static_cast<int32_t>(offsets.back());
      for (size_t i = 0; i < c.points.size(); ++i) {
        const Vec3& p = pc.positions[c.points[i]];
        points.insert(points.end(), {p.x(), p.y(), p.z()});
        if (i + 1 < c.points.size()) segments.insert(segments.end(), {first + int32_t(i), first + int32_t(i) + 1});
      }
      const int32_t n = static_cast<int32_t>(c.points.size());
      if (c.closed && n > 1) segments.insert(segments.end(), {first + n - 1, first});
      offsets.push_back(offsets.back() + n);
      tows.insert(tows.end(), {pc.tow_a, pc.tow_b});
      closed.push_back(c.closed ? 1 : 0);
      length.push_back(c.length);
    }
  }
  const uint64_t nc = closed.size();
  file.create_group("/curves");
  file.write_attribute<int64_t>("/curves", "num_curves", static_cast<int64_t>(nc));
  file.write_dataset("/curves/points", points.data(), points.size() / 3, 3);
  file.write_dataset("/curves/curve_offsets", offsets.data(), offsets.size(), 0);
  file.write_dataset("/curves/curve_tows", tows.data(), nc, 2);
  file.write_dataset("/curves/curve_closed", closed.data(), nc, 0);
  file.write_dataset("/curves/curve_length", length.data(), nc, 0);
  file.write_dataset("/curves/segments", segments.data(), segments.size() / 2, 2);
  if (segments.empty()) return {};
  XdmfGrid g;
  g.name = "curves";
  g.topology_type = "Polyline";
  g.nodes_per_element = 2;
  g.num_elements = segments.size() / 2;
  g.topology_dataset = "/curves/segments";
  g.num_points = points.size() / 3;
  g.geometry_dataset = "/curves/points";
  return {g};
}

void write_curves_file(const std::string& path, const std::vector<PairCurves>& pairs,
                       const std::vector<std::string>& protected_inputs) {
  AtomicFile h5(path, protected_inputs);
  AtomicFile xmf(xdmf_path_for(path), protected_inputs);
  std::vector<XdmfGrid> grids;
  {
    H5File f = H5File::create(h5.temp_path());
    grids = write_curves_group(f, pairs);
    f.close();
  }
  try {
    write_file_atomic(xmf.temp_path(), xdmf_document(std::filesystem::path(path).filename().string(), grids));
  } catch (const Error& e) {  // (named by the output, not by its temporary file)
    ErrorContext w = e.where();
    w.file = xmf.path();
    throw Error(e.message(), std::move(w));
  }
  h5.commit();
  xmf.commit();
}

}  // namespace rve::io
