#include "io/h5_store.h"

#include "core/error.h"
#include "io/atomic_file.h"
#include "io/raw_read.h"

#include <Eigen/Core>
#include <tbb/parallel_for.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>

namespace rve::io {

// Vertices and triangles go to and from HDF5 straight from the Tow's arrays.
static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be three packed doubles");
static_assert(sizeof(Tri) == 3 * sizeof(int32_t), "Tri must be three packed int32");

namespace {

constexpr const char* kRve = "/rve";
constexpr const char* kTows = "/tows";

std::string tow_label(size_t index) { return "#" + std::to_string(index); }

// Re-throws `e` with the file and (if not yet set) the tow filled in.
[[noreturn]] void rethrow_with(const Error& e, const std::string& file, const std::string& tow) {
  ErrorContext w = e.where();
  w.file = file;
  if (w.tow.empty()) w.tow = tow;
  throw Error(e.message(), std::move(w));
}

void write_provenance(H5File& f, const Provenance& p) {
  std::vector<std::string> paths, sha;
  std::vector<uint64_t> bytes;
  for (const InputFile& in : p.inputs) {
    paths.push_back(in.path);
    sha.push_back(in.sha256);
    bytes.push_back(in.bytes);
  }
  std::vector<std::string> keys, values;
  for (const auto& [k, v] : p.parameters) {
    keys.push_back(k);
    values.push_back(v);
  }
  f.write_attribute(kRve, "tool_version", p.tool_version);
  f.write_attribute(kRve, "input_paths", paths);
  f.write_attribute(kRve, "input_sha256", sha);
  f.write_attribute(kRve, "input_bytes", bytes.data(), bytes.size());
  f.write_attribute(kRve, "parameter_keys", keys);
  f.write_attribute(kRve, "parameter_values", values);
}

// --- reading helpers: each check names the object -------------------------

std::string attr(const std::string& object, const char* name) {
  return "attribute '" + std::string(name) + "' of '" + object + "'";
}

void require_attribute(const H5File& f, const std::string& object, const char* name) {
  if (!f.has_attribute(object, name)) {
    throw Error("missing " + attr(object, name), {.file = f.path()});
  }
}

template <h5::Scalar T>
std::vector<T> read_numbers(const H5File& f, const std::string& object, const char* name,
                            std::optional<size_t> count) {
  require_attribute(f, object, name);
  std::vector<T> v = f.read_attribute<T>(object, name);
  if (count && v.size() != *count) {
    throw Error(attr(object, name) + " holds " + std::to_string(v.size()) +
                    " values, expected " + std::to_string(*count),
                {.file = f.path()});
  }
  return v;
}

std::string read_string(const H5File& f, const std::string& object, const char* name) {
  require_attribute(f, object, name);
  return f.read_string_attribute(object, name);
}

std::vector<std::string> read_strings(const H5File& f, const char* name) {
  require_attribute(f, kRve, name);
  return f.read_string_array_attribute(kRve, name);
}

Vec3 read_corner(const H5File& f, const char* name) {
  const std::vector<double> v = read_numbers<double>(f, kRve, name, 3);
  for (double x : v) {
    if (std::isnan(x)) throw Error(attr(kRve, name) + " is NaN", {.file = f.path()});
  }
  return Vec3(v[0], v[1], v[2]);
}

void read_provenance(const H5File& f, Provenance& p) {
  p.tool_version = read_string(f, kRve, "tool_version");
  const std::vector<std::string> paths = read_strings(f, "input_paths");
  const std::vector<std::string> sha = read_strings(f, "input_sha256");
  const std::vector<uint64_t> bytes = read_numbers<uint64_t>(f, kRve, "input_bytes", paths.size());
  if (sha.size() != paths.size()) {
    throw Error(attr(kRve, "input_sha256") + " holds " + std::to_string(sha.size()) +
                    " strings, input_paths " + std::to_string(paths.size()),
                {.file = f.path()});
  }
  p.inputs.clear();
  for (size_t i = 0; i < paths.size(); ++i) p.inputs.push_back({paths[i], sha[i], bytes[i]});
  const std::vector<std::string> keys = read_strings(f, "parameter_keys");
  const std::vector<std::string> values = read_strings(f, "parameter_values");
  if (values.size() != keys.size()) {
    throw Error(attr(kRve, "parameter_values") + " holds " + std::to_string(values.size()) +
                    " strings, parameter_keys " + std::to_string(keys.size()),
                {.file = f.path()});
  }
  p.parameters.clear();
  for (size_t i = 0; i < keys.size(); ++i) p.parameters.emplace_back(keys[i], values[i]);
}

// Rows of an N x 3 dataset at `path` whose class is `type`.
uint64_t rows_of(const H5File& f, const std::string& path, h5::TypeClass type,
                 const char* type_name) {
  if (!f.is_dataset(path)) throw Error("missing dataset '" + path + "'", {.file = f.path()});
  const h5::DataInfo info = f.dataset_info(path);
  if (info.type != type) {
    throw Error("dataset '" + path + "' must hold " + type_name + " values", {.file = f.path()});
  }
  if (info.shape.size() != 2 || info.shape[1] != 3) {
    std::string shape;
    for (size_t k = 0; k < info.shape.size(); ++k) {
      shape += (k ? " x " : "") + std::to_string(info.shape[k]);
    }
    throw Error("dataset '" + path + "' has shape (" + shape + "), expected N x 3",
                {.file = f.path()});
  }
  return info.shape[0];
}

// Opens tow `index`: its name, shapes and arrays (sized, not filled). The
// raw data whose place HDF5 reports goes to `ranges` (read later, in
// parallel); the rest is read here.
Tow open_tow(const H5File& f, size_t index, size_t num_tows, std::vector<RawRange>& ranges) {
  const std::string group = tow_group_path(index, num_tows);
  if (!f.is_group(group)) throw Error("missing group '" + group + "'", {.file = f.path()});
  Tow t;
  t.name = read_string(f, group, "name");
  try {
    const uint64_t nv = rows_of(f, group + "/vertices", h5::TypeClass::kFloat, "floating-point");
    const uint64_t nf = rows_of(f, group + "/triangles", h5::TypeClass::kInteger, "integer");
    if (nv > static_cast<uint64_t>(std::numeric_limits<int32_t>::max())) {
      throw Error("dataset '" + group + "/vertices' has " + std::to_string(nv) +
                      " rows, more than int32 indices address",
                  {.file = f.path()});
    }
    t.vertices.resize(nv);
    t.triangles.resize(nf);
    auto plan = [&]<class T>(const std::string& path, T* out, uint64_t count) {
      const std::vector<H5File::RawExtent> ex = f.raw_extents<T>(path, count);
      if (ex.empty()) {
        f.read_dataset<T>(path, out, count);
        return;
      }
      for (const H5File::RawExtent& e : ex) ranges.push_back({e.file_offset, e.count * sizeof(T), out + e.first});
    };
    // (An empty vector's data() may be null: no member access through it.)
    plan(group + "/vertices", nv == 0 ? nullptr : t.vertices.data()->data(), 3 * nv);
    plan(group + "/triangles", nf == 0 ? nullptr : t.triangles.data()->data(), 3 * nf);
  } catch (const Error& e) {
    rethrow_with(e, f.path(), t.name);
  }
  return t;
}

void write_text_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw Error("cannot open for writing", {.file = path});
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  out.flush();
  if (!out) throw Error("write failed (disk full?)", {.file = path});
}

}  // namespace

std::string tow_group_name(size_t index, size_t num_tows) {
  size_t width = 1;
  for (size_t last = num_tows > 0 ? num_tows - 1 : 0; last >= 10; last /= 10) ++width;
  width = std::max<size_t>(width, 6);
  std::string digits = std::to_string(index);
  return std::string(width > digits.size() ? width - digits.size() : 0, '0') + digits;
}

std::string tow_group_path(size_t index, size_t num_tows) {
  return std::string(kTows) + "/" + tow_group_name(index, num_tows);
}

std::string xdmf_path_for(const std::string& h5_path) {
  return std::filesystem::path(h5_path).replace_extension(".xmf").string();
}

void validate_tow(const Tow& tow, size_t index, const std::string& file) {
  const std::string label = tow.name.empty() ? tow_label(index) : tow.name;
  const size_t nv = tow.vertices.size();
  if (nv > static_cast<size_t>(std::numeric_limits<int32_t>::max())) {
    throw Error(std::to_string(nv) + " vertices, more than int32 indices address",
                {.file = file, .tow = label});
  }
  // Vectorized whole-array checks first; the element loops run only to name
  // the culprit.
  using Coords = Eigen::Map<const Eigen::ArrayXd>;
  using Indices = Eigen::Map<const Eigen::Array<int32_t, Eigen::Dynamic, 1>>;
  if (nv > 0 && !Coords(tow.vertices.data()->data(), Eigen::Index(3 * nv)).allFinite()) {
    for (size_t v = 0; v < nv; ++v) {
      if (!tow.vertices[v].allFinite()) {
        throw Error("coordinate is not finite",
                    {.file = file, .tow = label, .element = int64_t(v), .element_kind = "vertex"});
      }
    }
  }
  const size_t nf = tow.triangles.size();
  if (nf == 0) return;
  const int32_t n = static_cast<int32_t>(nv);
  const Indices all(tow.triangles.data()->data(), Eigen::Index(3 * nf));
  if (all.minCoeff() >= 0 && all.maxCoeff() < n) return;
  for (size_t f = 0; f < nf; ++f) {
    for (int32_t k : tow.triangles[f]) {
      if (k < 0 || k >= n) {
        throw Error("vertex index " + std::to_string(k) + " out of range [0, " +
                        std::to_string(n) + ")",
                    {.file = file, .tow = label, .element = int64_t(f),
                     .element_kind = "triangle"});
      }
    }
  }
}

void write_rve_groups(H5File& f, const Rve& rve, const H5WriteOptions& options) {
  write_rve_groups(f, rve, options, kRveFormatVersion);
}

void write_rve_groups(H5File& f, const Rve& rve, const H5WriteOptions& options,
                      int32_t format_version) {
  const DatasetOptions ds{.chunk_rows = options.chunk_rows, .gzip_level = options.gzip_level,
                          .chunk_uncompressed = options.chunk_uncompressed};
  f.create_group(kRve);
  f.write_attribute<int32_t>(kRve, "format_version", format_version);
  f.write_attribute(kRve, "units", rve.units);
  f.write_attribute(kRve, "domain_min", rve.domain.min.data(), 3);
  f.write_attribute(kRve, "domain_max", rve.domain.max.data(), 3);
  const int8_t periodic[3] = {int8_t(rve.periodic[0]), int8_t(rve.periodic[1]),
                              int8_t(rve.periodic[2])};
  f.write_attribute(kRve, "periodic", periodic, 3);
  write_provenance(f, rve.provenance);

  const size_t n = rve.tows.size();
  f.create_group(kTows);
  f.write_attribute<int64_t>(kTows, "num_tows", static_cast<int64_t>(n));
  for (size_t i = 0; i < n; ++i) {
    const Tow& t = rve.tows[i];
    const std::string group = tow_group_path(i, n);
    try {
      f.create_group(group);
      f.write_attribute(group, "name", t.name);
      f.write_dataset(group + "/vertices", t.vertices.empty() ? nullptr : t.vertices.data()->data(),
                      t.vertices.size(), 3, ds);
      f.write_dataset(group + "/triangles",
                      t.triangles.empty() ? nullptr : t.triangles.data()->data(),
                      t.triangles.size(), 3, ds);
    } catch (const Error& e) {
      rethrow_with(e, f.path(), t.name.empty() ? tow_label(i) : t.name);
    }
  }
}

Rve read_rve_groups(const H5File& f, int32_t format_version) {
  if (!f.is_group(kRve)) throw Error("missing group '/rve'", {.file = f.path()});
  const std::vector<int32_t> version = read_numbers<int32_t>(f, kRve, "format_version", 1);
  if (version[0] != format_version) {
    throw Error("unsupported format_version " + std::to_string(version[0]) +
                    " (this reader accepts " + std::to_string(format_version) + ")",
                {.file = f.path()});
  }
  Rve rve;
  rve.units = read_string(f, kRve, "units");
  rve.domain.min = read_corner(f, "domain_min");
  rve.domain.max = read_corner(f, "domain_max");
  const std::vector<int8_t> periodic = read_numbers<int8_t>(f, kRve, "periodic", 3);
  for (int k = 0; k < 3; ++k) {
    if (periodic[k] != 0 && periodic[k] != 1) {
      throw Error(attr(kRve, "periodic") + " must hold 0 or 1", {.file = f.path()});
    }
    rve.periodic[k] = periodic[k] == 1;
  }
  read_provenance(f, rve.provenance);

  if (!f.is_group(kTows)) throw Error("missing group '/tows'", {.file = f.path()});
  const int64_t n = read_numbers<int64_t>(f, kTows, "num_tows", 1)[0];
  const std::vector<std::string> members = f.list_group(kTows);
  if (n < 0 || static_cast<uint64_t>(n) != members.size()) {
    throw Error("group '/tows' holds " + std::to_string(members.size()) +
                    " members but its num_tows is " + std::to_string(n),
                {.file = f.path()});
  }
  // HDF5 (serial) finds each tow's data; the raw reads and the validation
  // then run in parallel, and the first bad tow in tow order is reported.
  rve.tows.reserve(static_cast<size_t>(n));
  std::vector<RawRange> ranges;
  for (size_t i = 0; i < static_cast<size_t>(n); ++i) {
    try {
      rve.tows.push_back(open_tow(f, i, static_cast<size_t>(n), ranges));
    } catch (const Error& e) {
      rethrow_with(e, f.path(), tow_label(i));
    }
  }
  read_ranges(f.path(), ranges);
  std::vector<std::optional<Error>> bad(rve.tows.size());
  tbb::parallel_for(size_t(0), rve.tows.size(), [&](size_t i) {
    try {
      validate_tow(rve.tows[i], i, f.path());
    } catch (const Error& e) {
      bad[i] = e;
    }
  });
  for (size_t i = 0; i < bad.size(); ++i) {
    if (bad[i]) rethrow_with(*bad[i], f.path(), rve.tows[i].name.empty() ? tow_label(i) : rve.tows[i].name);
  }
  return rve;
}

void write_rve_hdf5(const std::string& path, const Rve& rve, const H5WriteOptions& options,
                    const std::vector<std::string>& protected_inputs,
                    const H5Extension& extension) {
  if (options.gzip_level < 0 || options.gzip_level > 9) {
    throw Error("gzip level must be 0..9, got " + std::to_string(options.gzip_level),
                {.file = path});
  }
  if (options.chunk_rows == 0) throw Error("chunk_rows must be > 0", {.file = path});
  for (size_t i = 0; i < rve.tows.size(); ++i) validate_tow(rve.tows[i], i, path);

  AtomicFile h5(path, protected_inputs);
  std::optional<AtomicFile> xmf;
  if (options.write_xdmf) {
    const std::string xmf_path = xdmf_path_for(path);
    if (std::filesystem::path(xmf_path) == std::filesystem::path(path)) {
      throw Error("the HDF5 file must not end in .xmf (its XDMF companion would replace it)",
                  {.file = path});
    }
    xmf.emplace(xmf_path, protected_inputs);
  }
  std::vector<XdmfGrid> extra;
  try {
    H5File f = H5File::create(h5.temp_path());
    write_rve_groups(f, rve, options);
    if (extension) extra = extension(f);
    f.close();
  } catch (const Error& e) {
    rethrow_with(e, path, "");
  }
  if (xmf) {
    const std::string name = std::filesystem::path(path).filename().string();
    try {
      write_text_file(xmf->temp_path(), xdmf_for_rve(rve, name, extra));
    } catch (const Error& e) {
      rethrow_with(e, xmf->path(), "");
    }
  }
  h5.commit();
  if (xmf) xmf->commit();
}

Rve read_rve_hdf5(const std::string& path) {
  const H5File f = H5File::open(path);
  return read_rve_groups(f);
}

}  // namespace rve::io
