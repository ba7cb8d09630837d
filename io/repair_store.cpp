#include "io/repair_store.h"

#include "core/error.h"
#include "io/atomic_file.h"
#include "io/curves_store.h"

#include <algorithm>
#include <filesystem>
#include <limits>
#include <optional>

namespace rve::io {

static_assert(sizeof(std::array<int32_t, 2>) == 2 * sizeof(int32_t));

namespace {

constexpr const char* kConstraints = "/constraints";
constexpr const char* kReport = "/report";
constexpr const char* kInterfaces = "/interfaces";

std::string interface_group(const TieInterface& t, size_t num_tows) {
  const int32_t a = std::min(t.winner, t.loser), b = std::max(t.winner, t.loser);
  return std::string(kInterfaces) + "/" + tow_group_name(a, num_tows) + "_" + tow_group_name(b, num_tows);
}

std::string pair_group(const PairConstraints& c, size_t num_tows) {
  return std::string(kConstraints) + "/" + tow_group_name(c.tow_a, num_tows) + "_" +
         tow_group_name(c.tow_b, num_tows);
}

[[noreturn]] void bad(const std::string& file, const std::string& what) {
  throw Error(what, {.file = file});
}

// Checks what write_repaired_hdf5 promises to refuse before writing anything.
void validate(const std::string& path, const RepairedRve& r) {
  const size_t n = r.rve.tows.size();
  if (r.parent_triangle.size() != n || r.input_triangles.size() != n ||
      r.repair_status.size() != n) {
    bad(path, "repaired RVE: per-tow lists do not match the " + std::to_string(n) + " tows");
  }
  if (!r.source_vertex.empty() && r.source_vertex.size() != n) {
    bad(path, "repaired RVE: source_vertex does not match the " + std::to_string(n) + " tows");
  }
  if (!r.source_tow.empty() && r.source_tow.size() != n) {
    bad(path, "repaired RVE: source_tow does not match the " + std::to_string(n) + " tows");
  }
  if (r.resolve_mode.empty() && (!r.resolve_status.empty() || !r.interfaces.empty())) {
    bad(path, "repaired RVE: resolve_status or interfaces without a resolve mode");
  }
  if (!r.resolve_mode.empty() && r.resolve_status.size() != n) {
    bad(path, "repaired RVE: resolve_status does not match the " + std::to_string(n) + " tows");
  }
  for (size_t k = 0; k < r.interfaces.size(); ++k) {
    const TieInterface& ti = r.interfaces[k];
    if (ti.winner < 0 || ti.loser < 0 || ti.winner == ti.loser || static_cast<size_t>(ti.winner) >= n ||
        static_cast<size_t>(ti.loser) >= n) {
      bad(path, "interface " + std::to_string(k) + " names tows " + std::to_string(ti.winner) + ", " +
                    std::to_string(ti.loser));
    }
    auto key = [](const TieInterface& x) {
      return std::pair(std::min(x.winner, x.loser), std::max(x.winner, x.loser));
    };
    if (k > 0 && key(r.interfaces[k - 1]) >= key(ti)) {
      bad(path, "interfaces are not sorted by tow pair at " + std::to_string(k));
    }
    const int64_t nw = static_cast<int64_t>(r.rve.tows[ti.winner].vertices.size());
    const int64_t nl = static_cast<int64_t>(r.rve.tows[ti.loser].vertices.size());
    const std::string who = "interface of tows " + std::to_string(ti.winner) + " and " + std::to_string(ti.loser);
    for (const auto& [w, l] : ti.vertex_pairs) {
      if (w < 0 || w >= nw || l < 0 || l >= nl) bad(path, who + ": vertex index out of range");
    }
    const int64_t fw = static_cast<int64_t>(r.rve.tows[ti.winner].triangles.size());
    const int64_t fl = static_cast<int64_t>(r.rve.tows[ti.loser].triangles.size());
    for (size_t j = 0; j < ti.triangle_pairs.size(); ++j) {
      const auto& [w, l] = ti.triangle_pairs[j];
      if (w < 0 || w >= fw || l < 0 || l >= fl) bad(path, who + ": triangle index out of range");
      if (j > 0 && !(ti.triangle_pairs[j - 1] < ti.triangle_pairs[j])) {
        bad(path, who + ": triangle_pairs not sorted and unique at row " + std::to_string(j));
      }
    }
  }
  for (size_t i = 0; i < n; ++i) {
    const Tow& t = r.rve.tows[i];
    validate_tow(t, i, path);
    if (!r.source_vertex.empty() && !r.source_vertex[i].empty()) {
      const std::vector<int32_t>& sv = r.source_vertex[i];
      if (sv.size() != t.vertices.size()) {
        throw Error("source_vertex holds " + std::to_string(sv.size()) + " entries for " +
                        std::to_string(t.vertices.size()) + " vertices",
                    {.file = path, .tow = t.name});
      }
      for (size_t v = 0; v < sv.size(); ++v) {
        if (sv[v] < -1) {
          throw Error("source vertex " + std::to_string(sv[v]) + " out of range",
                      {.file = path, .tow = t.name, .element = int64_t(v), .element_kind = "vertex"});
        }
      }
    }
    const std::vector<int32_t>& par = r.parent_triangle[i];
    if (par.size() != t.triangles.size()) {
      throw Error("parent_triangle holds " + std::to_string(par.size()) + " entries for " +
                      std::to_string(t.triangles.size()) + " triangles",
                  {.file = path, .tow = t.name});
    }
    const bool has_source_tow = !r.source_tow.empty() && !r.source_tow[i].empty();
    if (has_source_tow && r.source_tow[i].size() != par.size()) {
      throw Error("source_tow holds " + std::to_string(r.source_tow[i].size()) + " entries for " +
                      std::to_string(par.size()) + " triangles",
                  {.file = path, .tow = t.name});
    }
    for (size_t f = 0; f < par.size(); ++f) {
      const int32_t st = has_source_tow ? r.source_tow[i][f] : static_cast<int32_t>(i);
      if (st < 0 || static_cast<size_t>(st) >= n) {
        throw Error("source tow " + std::to_string(st) + " out of range",
                    {.file = path, .tow = t.name, .element = int64_t(f), .element_kind = "triangle"});
      }
      if (par[f] < 0 || par[f] >= r.input_triangles[st]) {
        throw Error("parent triangle " + std::to_string(par[f]) + " out of range",
                    {.file = path, .tow = t.name, .element = int64_t(f), .element_kind = "triangle"});
      }
    }
  }
  for (size_t k = 0; k < r.constraints.size(); ++k) {
    const PairConstraints& c = r.constraints[k];
    if (c.tow_a < 0 || c.tow_b <= c.tow_a || static_cast<size_t>(c.tow_b) >= n) {
      bad(path, "constraint pair " + std::to_string(k) + " names tows " + std::to_string(c.tow_a) +
                    ", " + std::to_string(c.tow_b));
    }
    if (k > 0 && std::pair(r.constraints[k - 1].tow_a, r.constraints[k - 1].tow_b) >=
                     std::pair(c.tow_a, c.tow_b)) {
      bad(path, "constraint pairs are not sorted by (tow_a, tow_b) at " + std::to_string(k));
    }
    const int64_t na = static_cast<int64_t>(r.rve.tows[c.tow_a].vertices.size());
    const int64_t nb = static_cast<int64_t>(r.rve.tows[c.tow_b].vertices.size());
    auto in_range = [](const std::vector<int32_t>& v, int64_t m) {
      for (int32_t x : v) if (x < 0 || x >= m) return false;
      return true;
    };
    bool ok = in_range(c.chain_a, na) && in_range(c.chain_b, nb);
    for (const auto& [a, b] : c.vertex_pairs) ok = ok && a >= 0 && a < na && b >= 0 && b < nb;
    const size_t nc = c.chain_closed.size();
    ok = ok && c.chain_offsets_a.size() == nc + 1 && c.chain_offsets_b.size() == nc + 1 &&
         c.chain_offsets_a.back() == static_cast<int64_t>(c.chain_a.size()) &&
         c.chain_offsets_b.back() == static_cast<int64_t>(c.chain_b.size());
    if (!ok) {
      bad(path, "constraints of tows " + std::to_string(c.tow_a) + " and " +
                    std::to_string(c.tow_b) + " are inconsistent (index out of range or offsets)");
    }
  }
}

void write_constraints(H5File& f, const std::vector<PairConstraints>& cs, size_t num_tows) {
  f.create_group(kConstraints);
  f.write_attribute<int64_t>(kConstraints, "num_pairs", static_cast<int64_t>(cs.size()));
  for (const PairConstraints& c : cs) {
    const std::string g = pair_group(c, num_tows);
    f.create_group(g);
    f.write_attribute<int32_t>(g, "tow_a", c.tow_a);
    f.write_attribute<int32_t>(g, "tow_b", c.tow_b);
    f.write_attribute<int64_t>(g, "unshared_a", c.unshared_a);
    f.write_attribute<int64_t>(g, "unshared_b", c.unshared_b);
    f.write_dataset(g + "/vertex_pairs", c.vertex_pairs.empty() ? nullptr : c.vertex_pairs.data()->data(),
                    c.vertex_pairs.size(), 2);
    f.write_dataset(g + "/chain_closed", c.chain_closed.data(), c.chain_closed.size(), 0);
    f.write_dataset(g + "/chain_offsets_a", c.chain_offsets_a.data(), c.chain_offsets_a.size(), 0);
    f.write_dataset(g + "/chain_a", c.chain_a.data(), c.chain_a.size(), 0);
    f.write_dataset(g + "/chain_offsets_b", c.chain_offsets_b.data(), c.chain_offsets_b.size(), 0);
    f.write_dataset(g + "/chain_b", c.chain_b.data(), c.chain_b.size(), 0);
  }
}

void write_interfaces(H5File& f, const RepairedRve& r, size_t num_tows) {
  f.create_group(kInterfaces);
  f.write_attribute(kInterfaces, "mode", r.resolve_mode);
  f.write_attribute<int64_t>(kInterfaces, "num_pairs", static_cast<int64_t>(r.interfaces.size()));
  for (const TieInterface& ti : r.interfaces) {
    const std::string g = interface_group(ti, num_tows);
    f.create_group(g);
    f.write_attribute<int32_t>(g, "winner", ti.winner);
    f.write_attribute<int32_t>(g, "loser", ti.loser);
    f.write_dataset(g + "/vertex_pairs", ti.vertex_pairs.empty() ? nullptr : ti.vertex_pairs.data()->data(),
                    ti.vertex_pairs.size(), 2);
    f.write_dataset(g + "/triangle_pairs", ti.triangle_pairs.empty() ? nullptr : ti.triangle_pairs.data()->data(),
                    ti.triangle_pairs.size(), 2);
  }
}

// --- reading ----------------------------------------------------------------

// The shape of dataset `path`; throws unless it exists with `rank` dimensions
// (and `cols` columns when rank is 2) of class `type`.
uint64_t rows_of(const H5File& f, const std::string& path, h5::TypeClass type, size_t rank,
                 uint64_t cols = 0) {
  if (!f.is_dataset(path)) bad(f.path(), "missing dataset '" + path + "'");
  const h5::DataInfo info = f.dataset_info(path);
  if (info.type != type || info.shape.size() != rank || (rank == 2 && info.shape[1] != cols)) {
    bad(f.path(), "dataset '" + path + "' has the wrong type or shape");
  }
  return info.shape[0];
}

template <h5::Scalar T>
std::vector<T> read_vector(const H5File& f, const std::string& path) {
  constexpr h5::TypeClass cls =
      std::is_floating_point_v<T> ? h5::TypeClass::kFloat : h5::TypeClass::kInteger;
  std::vector<T> v(rows_of(f, path, cls, 1));
  f.read_dataset<T>(path, v.data(), v.size());
  return v;
}

template <h5::Scalar T>
T read_scalar(const H5File& f, const std::string& object, const char* name) {
  if (!f.has_attribute(object, name)) {
    bad(f.path(), "missing attribute '" + std::string(name) + "' of '" + object + "'");
  }
  const std::vector<T> v = f.read_attribute<T>(object, name);
  if (v.size() != 1) bad(f.path(), "attribute '" + std::string(name) + "' of '" + object + "' is not a scalar");
  return v[0];
}

std::vector<std::array<int32_t, 2>> read_pairs(const H5File& f, const std::string& path) {
  std::vector<std::array<int32_t, 2>> v(rows_of(f, path, h5::TypeClass::kInteger, 2, 2));
  f.read_dataset<int32_t>(path, v.empty() ? nullptr : v.data()->data(), 2 * v.size());
  return v;
}

int32_t format_version_of(const H5File& f) {
  if (!f.is_group("/rve")) bad(f.path(), "missing group '/rve'");
  return read_scalar<int32_t>(f, "/rve", "format_version");
}

}  // namespace

void write_repaired_hdf5(const std::string& path, const RepairedRve& r,
                         const std::vector<PairCurves>& pairs, const H5WriteOptions& options,
                         const std::vector<std::string>& protected_inputs,
                         const std::function<std::string()>& late_report) {
  if (options.gzip_level < 0 || options.gzip_level > 9) {
    bad(path, "gzip level must be 0..9, got " + std::to_string(options.gzip_level));
  }
  if (options.chunk_rows == 0) bad(path, "chunk_rows must be > 0");
  validate(path, r);
  const DatasetOptions ds{.chunk_rows = options.chunk_rows, .gzip_level = options.gzip_level,
                          .chunk_uncompressed = options.chunk_uncompressed};

  AtomicFile h5(path, protected_inputs);
  std::optional<AtomicFile> xmf;
  if (options.write_xdmf) {
    const std::string xmf_path = xdmf_path_for(path);
    if (std::filesystem::path(xmf_path) == std::filesystem::path(path)) {
      bad(path, "the HDF5 file must not end in .xmf (its XDMF companion would replace it)");
    }
    xmf.emplace(xmf_path, protected_inputs);
  }
  std::vector<XdmfGrid> extra;
  try {
    H5File f = H5File::create(h5.temp_path());
    write_rve_groups(f, r.rve, options, kRepairedFormatVersion);
    const size_t n = r.rve.tows.size();
    for (size_t i = 0; i < n; ++i) {
      const std::string g = tow_group_path(i, n);
      const std::vector<int32_t>& par = r.parent_triangle[i];
      f.write_dataset(g + "/parent_triangle", par.data(), par.size(), 0, ds);
      if (!r.source_vertex.empty() && !r.source_vertex[i].empty()) {
        const std::vector<int32_t>& sv = r.source_vertex[i];
        f.write_dataset(g + "/source_vertex", sv.data(), sv.size(), 0, ds);
      }
      if (!r.source_tow.empty() && !r.source_tow[i].empty()) {
        const std::vector<int32_t>& st = r.source_tow[i];
        f.write_dataset(g + "/source_tow", st.data(), st.size(), 0, ds);
      }
      f.write_attribute<int64_t>(g, "input_triangles", r.input_triangles[i]);
      f.write_attribute(g, "repair_status", r.repair_status[i]);
      if (!r.resolve_mode.empty()) f.write_attribute(g, "resolve_status", r.resolve_status[i]);
    }
    extra = write_curves_group(f, pairs);
    write_constraints(f, r.constraints, n);
    if (!r.resolve_mode.empty()) write_interfaces(f, r, n);
    f.write_string_dataset(kReport, late_report ? late_report() : r.report_json);
    f.close();
  } catch (const Error& e) {
    ErrorContext w = e.where();
    w.file = path;
    throw Error(e.message(), std::move(w));
  }
  if (xmf) {
    const std::string name = std::filesystem::path(path).filename().string();
    try {
      write_file_atomic(xmf->temp_path(), xdmf_for_rve(r.rve, name, extra));
    } catch (const Error& e) {  // (named by the output, not by its temporary file)
      ErrorContext w = e.where();
      w.file = xmf->path();
      throw Error(e.message(), std::move(w));
    }
  }
  h5.commit();
  if (xmf) xmf->commit();
}

StoredCurves read_curves_group(const H5File& f) {
  StoredCurves c;
  if (!f.is_group("/curves")) bad(f.path(), "missing group '/curves'");
  c.points.resize(rows_of(f, "/curves/points", h5::TypeClass::kFloat, 2, 3));
  f.read_dataset<double>("/curves/points", c.points.empty() ? nullptr : c.points.data()->data(),
                         3 * c.points.size());
  c.curve_offsets = read_vector<int64_t>(f, "/curves/curve_offsets");
  c.curve_tows = read_pairs(f, "/curves/curve_tows");
  c.curve_closed = read_vector<int8_t>(f, "/curves/curve_closed");
  const size_t nc = c.curve_closed.size();
  if (c.curve_offsets.size() != nc + 1 || c.curve_tows.size() != nc ||
      c.curve_offsets.front() != 0 ||
      c.curve_offsets.back() != static_cast<int64_t>(c.points.size())) {
    bad(f.path(), "/curves: curve_offsets, curve_tows and curve_closed disagree");
  }
  return c;
}

RepairedRve read_repaired_hdf5(const std::string& path) {
  const H5File f = H5File::open(path);
  RepairedRve r;
  r.rve = read_rve_groups(f, kRepairedFormatVersion);
  const size_t n = r.rve.tows.size();
  for (size_t i = 0; i < n; ++i) {
    const std::string g = tow_group_path(i, n);
    r.parent_triangle.push_back(read_vector<int32_t>(f, g + "/parent_triangle"));
    r.source_vertex.push_back(f.is_dataset(g + "/source_vertex") ? read_vector<int32_t>(f, g + "/source_vertex")
                                                                 : std::vector<int32_t>());
    r.input_triangles.push_back(read_scalar<int64_t>(f, g, "input_triangles"));
    if (!f.has_attribute(g, "repair_status")) bad(path, "missing attribute 'repair_status' of '" + g + "'");
    r.repair_status.push_back(f.read_string_attribute(g, "repair_status"));
    r.source_tow.push_back(f.is_dataset(g + "/source_tow") ? read_vector<int32_t>(f, g + "/source_tow")
                                                           : std::vector<int32_t>());
  }
  if (f.is_group(kInterfaces)) {
    if (!f.has_attribute(kInterfaces, "mode")) bad(path, "missing attribute 'mode' of '/interfaces'");
    r.resolve_mode = f.read_string_attribute(kInterfaces, "mode");
    for (size_t i = 0; i < n; ++i) {
      const std::string g = tow_group_path(i, n);
      if (!f.has_attribute(g, "resolve_status")) bad(path, "missing attribute 'resolve_status' of '" + g + "'");
      r.resolve_status.push_back(f.read_string_attribute(g, "resolve_status"));
    }
    const int64_t ni = read_scalar<int64_t>(f, kInterfaces, "num_pairs");
    const std::vector<std::string> inames = f.list_group(kInterfaces);
    if (ni < 0 || static_cast<size_t>(ni) != inames.size()) {
      bad(path, "group '/interfaces' holds " + std::to_string(inames.size()) +
                    " members but its num_pairs is " + std::to_string(ni));
    }
    for (const std::string& name : inames) {
      const std::string g = std::string(kInterfaces) + "/" + name;
      TieInterface ti;
      ti.winner = read_scalar<int32_t>(f, g, "winner");
      ti.loser = read_scalar<int32_t>(f, g, "loser");
      if (ti.winner < 0 || ti.loser < 0 || static_cast<size_t>(std::max(ti.winner, ti.loser)) >= n ||
          ti.winner == ti.loser || interface_group(ti, n) != g) {
        bad(path, "group '" + g + "' names tows " + std::to_string(ti.winner) + ", " + std::to_string(ti.loser));
      }
      ti.vertex_pairs = read_pairs(f, g + "/vertex_pairs");
      if (f.is_dataset(g + "/triangle_pairs")) ti.triangle_pairs = read_pairs(f, g + "/triangle_pairs");
      r.interfaces.push_back(std::move(ti));
    }
  }
  if (!f.is_group(kConstraints)) bad(path, "missing group '/constraints'");
  const int64_t np = read_scalar<int64_t>(f, kConstraints, "num_pairs");
  const std::vector<std::string> names = f.list_group(kConstraints);
  if (np < 0 || static_cast<size_t>(np) != names.size()) {
    bad(path, "group '/constraints' holds " + std::to_string(names.size()) +
                  " members but its num_pairs is " + std::to_string(np));
  }
  for (const std::string& name : names) {
    const std::string g = std::string(kConstraints) + "/" + name;
    PairConstraints c;
    c.tow_a = read_scalar<int32_t>(f, g, "tow_a");
    c.tow_b = read_scalar<int32_t>(f, g, "tow_b");
    if (c.tow_a < 0 || c.tow_b <= c.tow_a || static_cast<size_t>(c.tow_b) >= n ||
        pair_group(c, n) != g) {
      bad(path, "group '" + g + "' names tows " + std::to_string(c.tow_a) + ", " + std::to_string(c.tow_b));
    }
    c.unshared_a = read_scalar<int64_t>(f, g, "unshared_a");
    c.unshared_b = read_scalar<int64_t>(f, g, "unshared_b");
    c.vertex_pairs = read_pairs(f, g + "/vertex_pairs");
    c.chain_closed = read_vector<int8_t>(f, g + "/chain_closed");
    c.chain_offsets_a = read_vector<int64_t>(f, g + "/chain_offsets_a");
    c.chain_a = read_vector<int32_t>(f, g + "/chain_a");
    c.chain_offsets_b = read_vector<int64_t>(f, g + "/chain_offsets_b");
    c.chain_b = read_vector<int32_t>(f, g + "/chain_b");
    r.constraints.push_back(std::move(c));
  }
  if (!f.is_dataset(kReport)) bad(path, "missing dataset '/report'");
  r.report_json = f.read_string_dataset(kReport);
  try {
    validate(path, r);
  } catch (const Error& e) {
    throw Error("invalid repaired RVE: " + e.message(), e.where());
  }
  return r;
}

Rve read_rve_any_hdf5(const std::string& path) {
  const H5File f = H5File::open(path);
  const int32_t v = format_version_of(f);
  if (v != kRveFormatVersion && v != kRepairedFormatVersion) {
    bad(path, "unsupported format_version " + std::to_string(v) + " (this reader accepts " +
                  std::to_string(kRveFormatVersion) + " and " +
                  std::to_string(kRepairedFormatVersion) + ")");
  }
  return read_rve_groups(f, v);
}

}  // namespace rve::io
