#include "io/h5_handle.h"

#include "core/error.h"

#include <hdf5.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <mutex>

namespace rve::io {

static_assert(std::is_same_v<hid_t, h5::Id>, "h5::Id must be HDF5's hid_t");
static_assert(sizeof(hsize_t) == sizeof(uint64_t));

namespace {

using h5::DataInfo;
using h5::Handle;
using h5::TypeClass;
using Kind = h5::Handle::Kind;

// Uncompressed datasets up to this size are compact (stored in their object
// header, whose limit is 64 KiB in all).
constexpr uint64_t kCompactBytes = 16 * 1024;

// Switches off HDF5's printing of its error stack (the stack is still kept,
// and reason() reads it). Called before any other HDF5 call of this module.
// Also keeps HDF5 from shutting down at exit (H5dont_atexit, which must come
// before the library starts): every file this module writes is closed, or
// its close has failed, before then, and after a failed close (a full disk)
// HDF5's exit-time shutdown crashed in H5F__close_cb (signal 11 instead of
// exit code 4, in repair and generate alike).
void quiet_hdf5() {
  static std::once_flag once;
  std::call_once(once, [] {
    H5dont_atexit();
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  });
}

herr_t deepest_error(unsigned /*n*/, const H5E_error2_t* e, void* data) {
  if (e->desc != nullptr && e->desc[0] != '\0') *static_cast<std::string*>(data) = e->desc;
  return 0;
}

// The innermost description on HDF5's error stack, which is then cleared.
// A failed system call's description ("file write failed: time = ...,
// filename = '<the temporary file>', ..., error message = 'No space left on
// device', buf = ...", over two lines) is cut to its first words and the
// system's message.
std::string reason() {
  std::string s;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, deepest_error, &s);
  H5Eclear2(H5E_DEFAULT);
  const std::string key = "error message = '";
  if (const size_t m = s.find(key); m != std::string::npos) {
    const size_t b = m + key.size(), e = s.find('\'', b);
    const size_t head = std::min(s.find(':'), s.find(','));
    s = s.substr(0, head) + ": " + s.substr(b, e == std::string::npos ? std::string::npos : e - b);
  }
  return s;
}

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  const std::string r = reason();
  throw Error("HDF5: " + what + (r.empty() ? std::string() : ": " + r), {.file = file});
}

Handle own(hid_t id, Kind kind, const std::string& file, const std::string& what) {
  if (id < 0) fail(file, what);
  return Handle(id, kind);
}

void check(herr_t status, const std::string& file, const std::string& what) {
  if (status < 0) fail(file, what);
}

std::string quoted(const std::string& path) { return "'" + path + "'"; }
std::string attr_name(const std::string& object, const std::string& name) {
  return "attribute '" + name + "' of " + quoted(object);
}

// Fixed little-endian file types, so the bytes do not depend on the machine.
template <h5::Scalar T>
hid_t file_type() {
  if constexpr (std::is_same_v<T, double>) return H5T_IEEE_F64LE;
  if constexpr (std::is_same_v<T, float>) return H5T_IEEE_F32LE;
  if constexpr (std::is_same_v<T, int8_t>) return H5T_STD_I8LE;
  if constexpr (std::is_same_v<T, uint8_t>) return H5T_STD_U8LE;
  if constexpr (std::is_same_v<T, int32_t>) return H5T_STD_I32LE;
  if constexpr (std::is_same_v<T, uint32_t>) return H5T_STD_U32LE;
  if constexpr (std::is_same_v<T, int64_t>) return H5T_STD_I64LE;
  if constexpr (std::is_same_v<T, uint64_t>) return H5T_STD_U64LE;
}

template <h5::Scalar T>
hid_t memory_type() {
  if constexpr (std::is_same_v<T, double>) return H5T_NATIVE_DOUBLE;
  if constexpr (std::is_same_v<T, float>) return H5T_NATIVE_FLOAT;
  if constexpr (std::is_same_v<T, int8_t>) return H5T_NATIVE_INT8;
  if constexpr (std::is_same_v<T, uint8_t>) return H5T_NATIVE_UINT8;
  if constexpr (std::is_same_v<T, int32_t>) return H5T_NATIVE_INT32;
  if constexpr (std::is_same_v<T, uint32_t>) return H5T_NATIVE_UINT32;
  if constexpr (std::is_same_v<T, int64_t>) return H5T_NATIVE_INT64;
  if constexpr (std::is_same_v<T, uint64_t>) return H5T_NATIVE_UINT64;
}

template <h5::Scalar T>
TypeClass class_of() {
  return std::is_floating_point_v<T> ? TypeClass::kFloat : TypeClass::kInteger;
}

const char* class_name(TypeClass c) {
  switch (c) {
    case TypeClass::kInteger: return "integer";
    case TypeClass::kFloat: return "floating-point";
    case TypeClass::kString: return "string";
    case TypeClass::kOther: break;
  }
  return "unsupported";
}

// A property list with object time tracking off (groups, datasets, files).
Handle untimed_plist(hid_t cls, const std::string& file) {
  Handle p = own(H5Pcreate(cls), Kind::kPropList, file, "cannot create a property list");
  check(H5Pset_obj_track_times(p.get(), false), file, "cannot switch off time tracking");
  return p;
}

// Dataset access with no chunk cache. Our datasets are written and read whole,
// each chunk once: without a cache HDF5 moves unfiltered chunks straight
// between the caller's buffer and the file (no copy), and filters each
// deflated chunk once in a temporary buffer.
Handle uncached_access(const std::string& file) {
  Handle p = own(H5Pcreate(H5P_DATASET_ACCESS), Kind::kPropList, file,
                 "cannot create a property list");
  check(H5Pset_chunk_cache(p.get(), H5D_CHUNK_CACHE_NSLOTS_DEFAULT, 0, 1.0), file,
        "cannot set the chunk cache");
  return p;
}

// Shape, class and size of a dataset or attribute given its space and type.
DataInfo describe(hid_t space, hid_t type, const std::string& file, const std::string& what) {
  DataInfo info;
  const H5S_class_t sc = H5Sget_simple_extent_type(space);
  if (sc == H5S_NO_CLASS) fail(file, "cannot read the shape of " + what);
  if (sc == H5S_NULL) {
    info.shape = {0};
  } else if (sc == H5S_SIMPLE) {
    const int rank = H5Sget_simple_extent_ndims(space);
    if (rank < 0) fail(file, "cannot read the rank of " + what);
    info.shape.resize(static_cast<size_t>(rank));
    if (H5Sget_simple_extent_dims(space, reinterpret_cast<hsize_t*>(info.shape.data()),
                                  nullptr) < 0) {
      fail(file, "cannot read the dimensions of " + what);
    }
  }
  switch (H5Tget_class(type)) {
    case H5T_INTEGER: info.type = TypeClass::kInteger; break;
    case H5T_FLOAT: info.type = TypeClass::kFloat; break;
    case H5T_STRING: info.type = TypeClass::kString; break;
    case H5T_NO_CLASS: fail(file, "cannot read the type of " + what);
    default: info.type = TypeClass::kOther; break;
  }
  const htri_t variable = info.type == TypeClass::kString ? H5Tis_variable_str(type) : 0;
  if (variable < 0) fail(file, "cannot read the string type of " + what);
  info.type_size = variable > 0 ? 0 : H5Tget_size(type);
  return info;
}

// A fixed-length, NUL-terminated UTF-8 string type of `length` + 1 bytes.
Handle string_type(size_t length, const std::string& file) {
  Handle t = own(H5Tcopy(H5T_C_S1), Kind::kDatatype, file, "cannot create a string type");
  check(H5Tset_size(t.get(), length + 1), file, "cannot size a string type");
  check(H5Tset_strpad(t.get(), H5T_STR_NULLTERM), file, "cannot set string padding");
  check(H5Tset_cset(t.get(), H5T_CSET_UTF8), file, "cannot set string encoding");
  return t;
}

// The memory type for reading variable-length strings of file type `ftype`:
// its character set kept (h5py, for one, writes Python strings as UTF-8; HDF5
// has no conversion between ASCII and UTF-8 strings, so a memory type of the
// other set fails the read). The bytes come as they are either way.
Handle vlen_string_type(hid_t ftype, const std::string& file) {
  Handle t = own(H5Tcopy(H5T_C_S1), Kind::kDatatype, file, "cannot create a string type");
  check(H5Tset_size(t.get(), H5T_VARIABLE), file, "cannot size a string type");
  const H5T_cset_t cset = H5Tget_cset(ftype);
  if (cset < 0) fail(file, "cannot read the character set of a string type");
  check(H5Tset_cset(t.get(), cset), file, "cannot set string encoding");
  return t;
}

// Reads every element of a string attribute, fixed or variable length.
std::vector<std::string> read_strings(hid_t attr, const DataInfo& info, const std::string& file,
                                      const std::string& what) {
  const size_t n = static_cast<size_t>(info.num_elements());
  std::vector<std::string> out(n);
  if (n == 0) return out;
  Handle ftype = own(H5Aget_type(attr), Kind::kDatatype, file, "cannot read the type of " + what);
  if (info.type_size == 0) {  // variable length
    Handle mtype = vlen_string_type(ftype.get(), file);
    std::vector<char*> ptrs(n, nullptr);
    check(H5Aread(attr, mtype.get(), ptrs.data()), file, "cannot read " + what);
    for (size_t i = 0; i < n; ++i) {
      if (ptrs[i] != nullptr) out[i] = ptrs[i];
    }
    Handle space = own(H5Aget_space(attr), Kind::kDataspace, file, "cannot read " + what);
    check(H5Dvlen_reclaim(mtype.get(), space.get(), H5P_DEFAULT, ptrs.data()), file,
          "cannot free " + what);
    return out;
  }
  const size_t width = info.type_size;
  std::vector<char> buf(n * width, '\0');
  check(H5Aread(attr, ftype.get(), buf.data()), file, "cannot read " + what);
  for (size_t i = 0; i < n; ++i) {
    const char* s = buf.data() + i * width;
    out[i].assign(s, std::find(s, s + width, '\0'));
  }
  return out;
}

}  // namespace

// ---------------------------------------------------------------------------
// Handle, DataInfo

namespace h5 {

namespace {
herr_t close_id(Id id, Handle::Kind kind) {
  switch (kind) {
    case Kind::kFile: return H5Fclose(id);
    case Kind::kGroup: return H5Gclose(id);
    case Kind::kDataset: return H5Dclose(id);
    case Kind::kDataspace: return H5Sclose(id);
    case Kind::kDatatype: return H5Tclose(id);
    case Kind::kPropList: return H5Pclose(id);
    case Kind::kAttribute: return H5Aclose(id);
    case Kind::kObject: return H5Oclose(id);
  }
  return -1;
}
}  // namespace

Handle::~Handle() {
  if (valid()) {
    if (close_id(id_, kind_) < 0) H5Eclear2(H5E_DEFAULT);
  }
}

Handle& Handle::operator=(Handle&& o) noexcept {
  if (this != &o) {
    if (valid() && close_id(id_, kind_) < 0) H5Eclear2(H5E_DEFAULT);
    id_ = o.id_;
    kind_ = o.kind_;
    o.id_ = -1;
  }
  return *this;
}

void Handle::close(const std::string& file) {
  if (!valid()) return;
  const Id id = id_;
  id_ = -1;
  if (close_id(id, kind_) < 0) fail(file, "cannot close (data may not have been written)");
}

uint64_t DataInfo::num_elements() const {
  uint64_t n = 1;
  for (uint64_t d : shape) n *= d;
  return n;
}

}  // namespace h5

// ---------------------------------------------------------------------------
// Opening

H5File H5File::create(const std::string& path) {
  quiet_hdf5();
  Handle fcpl = untimed_plist(H5P_FILE_CREATE, path);  // the root group's times
  Handle fapl = own(H5Pcreate(H5P_FILE_ACCESS), Kind::kPropList, path,
                    "cannot create a property list");
  check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_V18), path,
        "cannot fix the library version bounds");
  Handle f = own(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, fcpl.get(), fapl.get()), Kind::kFile,
                 path, "cannot create the file");
  return H5File(path, std::move(f));
}

H5File H5File::open(const std::string& path, Mode mode) {
  quiet_hdf5();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw Error("no such file (or not a regular file)", {.file = path});
  }
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
  if (is_hdf5 < 0) fail(path, "cannot read the file");
  if (is_hdf5 == 0) throw Error("not an HDF5 file", {.file = path});
  const unsigned flags = mode == Mode::kReadWrite ? H5F_ACC_RDWR : H5F_ACC_RDONLY;
  Handle f = own(H5Fopen(path.c_str(), flags, H5P_DEFAULT), Kind::kFile, path,
                 "cannot open the file");
  return H5File(path, std::move(f));
}

// ---------------------------------------------------------------------------
// Writing

std::pair<h5::Id, std::string> H5File::parent_of(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos || slash == 0) return {id(), path};
  const std::string parent = path.substr(0, slash);
  if (parent != group_path_) {
    group_path_.clear();
    group_.close(path_);
    group_ = own(H5Gopen2(id(), parent.c_str(), H5P_DEFAULT), Kind::kGroup, path_, "cannot open group " + quoted(parent));
    group_path_ = parent;
  }
  return {group_.get(), path.substr(slash + 1)};
}

h5::Id H5File::object_for_write(const std::string& object) {
  return !group_path_.empty() && object == group_path_ ? group_.get() : id();
}

h5::Id H5File::untimed_group_plist() {
  if (!gcpl_.valid()) {
    Handle made = untimed_plist(H5P_GROUP_CREATE, path_);
    // Room for the links of a typical group (a tow's or a pair's datasets)
    // in its first object header, instead of a continuation block added
    // later: 0.237 -> 0.22 s for the 10,752 datasets of the 5 M-triangle
    // RVE's constraints.
    check(H5Pset_est_link_info(made.get(), 8, 16), path_, "cannot set the link estimate of a property list");
    gcpl_ = std::move(made);
  }
  return gcpl_.get();
}

h5::Id H5File::unchunked_plist(bool compact) {
  Handle& p = compact ? dcpl_compact_ : dcpl_contiguous_;
  if (!p.valid()) {
    Handle made = untimed_plist(H5P_DATASET_CREATE, path_);
    check(H5Pset_layout(made.get(), compact ? H5D_COMPACT : H5D_CONTIGUOUS), path_,
          "cannot set the layout of a property list");
    check(H5Pset_fill_time(made.get(), H5D_FILL_TIME_NEVER), path_,
          "cannot set the fill time of a property list");
    p = std::move(made);
  }
  return p.get();
}

h5::Id H5File::uncached_plist() {
  if (!dapl_.valid()) dapl_ = uncached_access(path_);
  return dapl_.get();
}

void H5File::create_group(const std::string& path) {
  const auto [where, name] = parent_of(path);
  Handle g = own(H5Gcreate2(where, name.c_str(), H5P_DEFAULT, untimed_group_plist(), H5P_DEFAULT), Kind::kGroup,
                 path_, "cannot create group " + quoted(path));
  // Writes into a new group usually follow: it becomes the open group.
  group_path_.clear();
  group_.close(path_);
  group_ = std::move(g);
  group_path_ = path;
}

template <h5::Scalar T>
void H5File::write_dataset(const std::string& path, const T* data, uint64_t rows, uint64_t cols,
                           const DatasetOptions& options) {
  const std::string what = "dataset " + quoted(path);
  if (options.chunk_rows == 0) throw Error("chunk_rows must be > 0 for " + what, {.file = path_});
  if (options.gzip_level < 0 || options.gzip_level > 9) {
    throw Error("gzip level must be 0..9 for " + what, {.file = path_});
  }
  const int rank = cols == 0 ? 1 : 2;
  const hsize_t dims[2] = {rows, cols};
  Handle space = own(H5Screate_simple(rank, dims, nullptr), Kind::kDataspace, path_,
                     "cannot create the dataspace of " + what);
  const uint64_t bytes = rows * std::max<uint64_t>(cols, 1) * sizeof(T);
  h5::Id dcpl = H5P_DEFAULT;
  Handle own_dcpl;  // a chunked dataset's list (its chunk shape is its own)
  if (rows > 0 && options.gzip_level == 0 && !options.chunk_uncompressed) {
    // Uncompressed: no chunk index to build. A small dataset lives in its
    // object header (compact: one metadata write instead of a B-tree and a
    // raw-data block), a large one in one contiguous block.
    dcpl = unchunked_plist(bytes <= kCompactBytes);
  } else {
    own_dcpl = untimed_plist(H5P_DATASET_CREATE, path_);
    dcpl = own_dcpl.get();
    if (rows > 0) {
      const hsize_t chunk[2] = {std::min<hsize_t>(options.chunk_rows, rows), cols};
      check(H5Pset_chunk(dcpl, rank, chunk), path_, "cannot set the chunks of " + what);
      // Every chunk is written in full, so fill values would only cost time.
      check(H5Pset_fill_time(dcpl, H5D_FILL_TIME_NEVER), path_, "cannot set the fill time of " + what);
      if (options.gzip_level > 0) {
        if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) <= 0) {
          throw Error("this HDF5 library has no deflate filter (" + what + ")", {.file = path_});
        }
        check(H5Pset_deflate(dcpl, static_cast<unsigned>(options.gzip_level)), path_,
              "cannot set compression of " + what);
      }
    }
  }
  const auto [where, name] = parent_of(path);
  Handle ds = own(H5Dcreate2(where, name.c_str(), file_type<T>(), space.get(), H5P_DEFAULT,
                             dcpl, uncached_plist()),
                  Kind::kDataset, path_, "cannot create " + what);
  if (rows > 0) {
    check(H5Dwrite(ds.get(), memory_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data), path_,
          "cannot write " + what);
  }
  ds.close(path_);
}

namespace {
// `at`: the file, or the open group when that is `object` (then named ".").
void write_attribute_raw(hid_t at, bool at_object, const std::string& fname, const std::string& object,
                         const std::string& name, hid_t ftype, hid_t mtype, hid_t space,
                         const void* data, size_t count) {
  const std::string what = attr_name(object, name);
  Handle a = own(H5Acreate_by_name(at, at_object ? "." : object.c_str(), name.c_str(), ftype, space, H5P_DEFAULT,
                                   H5P_DEFAULT, H5P_DEFAULT),
                 Kind::kAttribute, fname, "cannot create " + what);
  // HDF5 refuses a null buffer even for zero elements: nothing to write then.
  if (count > 0) check(H5Awrite(a.get(), mtype, data), fname, "cannot write " + what);
  a.close(fname);
}
}  // namespace

template <h5::Scalar T>
void H5File::write_attribute(const std::string& object, const std::string& name, const T* values,
                             size_t count) {
  const hsize_t dims[1] = {count};
  Handle space = own(H5Screate_simple(1, dims, nullptr), Kind::kDataspace, path_,
                     "cannot create the dataspace of " + attr_name(object, name));
  const h5::Id at = object_for_write(object);
  write_attribute_raw(at, at != id(), path_, object, name, file_type<T>(), memory_type<T>(), space.get(),
                      values, count);
}

template <h5::Scalar T>
void H5File::write_attribute(const std::string& object, const std::string& name, T value) {
  Handle space = own(H5Screate(H5S_SCALAR), Kind::kDataspace, path_,
                     "cannot create the dataspace of " + attr_name(object, name));
  const h5::Id at = object_for_write(object);
  write_attribute_raw(at, at != id(), path_, object, name, file_type<T>(), memory_type<T>(), space.get(),
                      &value, 1);
}

void H5File::write_attribute(const std::string& object, const std::string& name,
                             const std::string& value) {
  if (value.find('\0') != std::string::npos) {
    throw Error("string for " + attr_name(object, name) + " contains a NUL byte", {.file = path_});
  }
  Handle type = string_type(value.size(), path_);
  Handle space = own(H5Screate(H5S_SCALAR), Kind::kDataspace, path_,
                     "cannot create the dataspace of " + attr_name(object, name));
  const h5::Id at = object_for_write(object);
  write_attribute_raw(at, at != id(), path_, object, name, type.get(), type.get(), space.get(),
                      value.c_str(), 1);
}

void H5File::write_attribute(const std::string& object, const std::string& name,
                             const std::vector<std::string>& values) {
  size_t width = 0;
  for (const std::string& v : values) {
    if (v.find('\0') != std::string::npos) {
      throw Error("string for " + attr_name(object, name) + " contains a NUL byte",
                  {.file = path_});
    }
    width = std::max(width, v.size());
  }
  ++width;  // the terminating NUL
  std::vector<char> buf(values.size() * width, '\0');
  for (size_t i = 0; i < values.size(); ++i) {
    std::memcpy(buf.data() + i * width, values[i].data(), values[i].size());
  }
  Handle type = string_type(width - 1, path_);
  const hsize_t dims[1] = {values.size()};
  Handle space = own(H5Screate_simple(1, dims, nullptr), Kind::kDataspace, path_,
                     "cannot create the dataspace of " + attr_name(object, name));
  const h5::Id at = object_for_write(object);
  write_attribute_raw(at, at != id(), path_, object, name, type.get(), type.get(), space.get(), buf.data(),
                      values.size());
}

void H5File::write_string_dataset(const std::string& path, const std::string& text) {
  const std::string what = "dataset " + quoted(path);
  if (text.find('\0') != std::string::npos) {
    throw Error("string for " + what + " contains a NUL byte", {.file = path_});
  }
  Handle type = string_type(text.size(), path_);
  Handle space = own(H5Screate(H5S_SCALAR), Kind::kDataspace, path_,
                     "cannot create the dataspace of " + what);
  Handle dcpl = untimed_plist(H5P_DATASET_CREATE, path_);
  const auto [where, name] = parent_of(path);
  Handle ds = own(H5Dcreate2(where, name.c_str(), type.get(), space.get(), H5P_DEFAULT,
                             dcpl.get(), H5P_DEFAULT),
                  Kind::kDataset, path_, "cannot create " + what);
  check(H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, text.c_str()), path_,
        "cannot write " + what);
  ds.close(path_);
}

void H5File::remove(const std::string& path) {
  group_path_.clear();  // it may be the open group, or hold it
  group_.close(path_);
  check(H5Ldelete(id(), path.c_str(), H5P_DEFAULT), path_, "cannot remove " + quoted(path));
}

void H5File::remove_attribute(const std::string& object, const std::string& name) {
  check(H5Adelete_by_name(id(), object.c_str(), name.c_str(), H5P_DEFAULT), path_,
        "cannot remove " + attr_name(object, name));
}

// ---------------------------------------------------------------------------
// Reading

namespace {
// The HDF5 identifier type (H5I_GROUP, H5I_DATASET, ...) of the object at
// `path`, or H5I_BADID when some component of the path does not exist.
H5I_type_t object_kind(hid_t file, const std::string& fname, const std::string& path) {
  if (path.empty() || path[0] != '/') {
    throw Error("HDF5 object path must be absolute: " + quoted(path), {.file = fname});
  }
  size_t pos = 0;
  while (pos + 1 < path.size()) {
    const size_t next = std::min(path.find('/', pos + 1), path.size());
    const std::string prefix = path.substr(0, next);
    const htri_t e = H5Lexists(file, prefix.c_str(), H5P_DEFAULT);
    if (e < 0) fail(fname, "cannot look up " + quoted(prefix));
    if (e == 0) return H5I_BADID;
    if (H5Oexists_by_name(file, prefix.c_str(), H5P_DEFAULT) <= 0) {  // dangling link
      H5Eclear2(H5E_DEFAULT);
      return H5I_BADID;
    }
    if (next < path.size()) {
      Handle o = own(H5Oopen(file, prefix.c_str(), H5P_DEFAULT), Kind::kObject, fname,
                     "cannot open " + quoted(prefix));
      if (H5Iget_type(o.get()) != H5I_GROUP) return H5I_BADID;
    }
    pos = next;
  }
  Handle o = own(H5Oopen(file, path.c_str(), H5P_DEFAULT), Kind::kObject, fname,
                 "cannot open " + quoted(path));
  return H5Iget_type(o.get());
}

herr_t collect_name(hid_t /*group*/, const char* name, const H5L_info_t* /*info*/, void* data) {
  static_cast<std::vector<std::string>*>(data)->emplace_back(name);
  return 0;
}
}  // namespace

bool H5File::exists(const std::string& path) const {
  return object_kind(id(), path_, path) != H5I_BADID;
}

bool H5File::is_group(const std::string& path) const {
  return object_kind(id(), path_, path) == H5I_GROUP;
}

bool H5File::is_dataset(const std::string& path) const {
  return object_kind(id(), path_, path) == H5I_DATASET;
}

bool H5File::has_attribute(const std::string& object, const std::string& name) const {
  if (!exists(object)) return false;
  const htri_t e = H5Aexists_by_name(id(), object.c_str(), name.c_str(), H5P_DEFAULT);
  if (e < 0) fail(path_, "cannot look up " + attr_name(object, name));
  return e > 0;
}

std::vector<std::string> H5File::list_group(const std::string& path) const {
  Handle g = own(H5Gopen2(id(), path.c_str(), H5P_DEFAULT), Kind::kGroup, path_,
                 "cannot open group " + quoted(path));
  std::vector<std::string> names;
  hsize_t idx = 0;
  check(H5Literate(g.get(), H5_INDEX_NAME, H5_ITER_INC, &idx, collect_name, &names), path_,
        "cannot list group " + quoted(path));
  return names;
}

h5::DataInfo H5File::dataset_info(const std::string& path) const {
  const std::string what = "dataset " + quoted(path);
  Handle ds = own(H5Dopen2(id(), path.c_str(), H5P_DEFAULT), Kind::kDataset, path_,
                  "cannot open " + what);
  Handle space = own(H5Dget_space(ds.get()), Kind::kDataspace, path_, "cannot read " + what);
  Handle type = own(H5Dget_type(ds.get()), Kind::kDatatype, path_, "cannot read " + what);
  return describe(space.get(), type.get(), path_, what);
}

h5::DataInfo H5File::attribute_info(const std::string& object, const std::string& name) const {
  const std::string what = attr_name(object, name);
  Handle a = own(H5Aopen_by_name(id(), object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT),
                 Kind::kAttribute, path_, "cannot open " + what);
  Handle space = own(H5Aget_space(a.get()), Kind::kDataspace, path_, "cannot read " + what);
  Handle type = own(H5Aget_type(a.get()), Kind::kDatatype, path_, "cannot read " + what);
  return describe(space.get(), type.get(), path_, what);
}

template <h5::Scalar T>
void H5File::read_dataset(const std::string& path, T* out, uint64_t count) const {
  const std::string what = "dataset " + quoted(path);
  Handle dapl = uncached_access(path_);
  Handle ds = own(H5Dopen2(id(), path.c_str(), dapl.get()), Kind::kDataset, path_,
                  "cannot open " + what);
  Handle space = own(H5Dget_space(ds.get()), Kind::kDataspace, path_, "cannot read " + what);
  Handle type = own(H5Dget_type(ds.get()), Kind::kDatatype, path_, "cannot read " + what);
  const DataInfo info = describe(space.get(), type.get(), path_, what);
  if (info.type != class_of<T>()) {
    throw Error(what + " holds " + class_name(info.type) + " data, expected " +
                    class_name(class_of<T>()),
                {.file = path_});
  }
  if (info.num_elements() != count) {
    throw Error(what + " holds " + std::to_string(info.num_elements()) + " elements, expected " +
                    std::to_string(count),
                {.file = path_});
  }
  if (count > 0) {
    check(H5Dread(ds.get(), memory_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out), path_,
          "cannot read " + what);
  }
}

template <h5::Scalar T>
std::vector<H5File::RawExtent> H5File::raw_extents(const std::string& path, uint64_t count) const {
  std::vector<RawExtent> none;
  const std::string what = "dataset " + quoted(path);
  Handle dapl = uncached_access(path_);
  Handle ds = own(H5Dopen2(id(), path.c_str(), dapl.get()), Kind::kDataset, path_, "cannot open " + what);
  Handle space = own(H5Dget_space(ds.get()), Kind::kDataspace, path_, "cannot read " + what);
  Handle type = own(H5Dget_type(ds.get()), Kind::kDatatype, path_, "cannot read " + what);
  const DataInfo info = describe(space.get(), type.get(), path_, what);
  if (count == 0 || info.num_elements() != count || H5Tequal(type.get(), memory_type<T>()) <= 0) return none;
  Handle dcpl = own(H5Dget_create_plist(ds.get()), Kind::kPropList, path_, "cannot read " + what);
  if (H5Pget_nfilters(dcpl.get()) != 0) return none;
  const H5D_layout_t layout = H5Pget_layout(dcpl.get());
  if (layout == H5D_CONTIGUOUS) {
    const haddr_t addr = H5Dget_offset(ds.get());
    if (addr == HADDR_UNDEF) return none;
    return {{addr, 0, count}};
  }
  if (layout != H5D_CHUNKED || info.shape.empty() || info.shape.size() > 2) return none;
  hsize_t chunk[2] = {0, 0};
  if (H5Pget_chunk(dcpl.get(), 2, chunk) != static_cast<int>(info.shape.size())) return none;
  const uint64_t cols = info.shape.size() == 2 ? info.shape[1] : 1;
  if (info.shape.size() == 2 && chunk[1] != cols) return none;  // whole rows per chunk only
  hsize_t chunks = 0;
  if (H5Dget_num_chunks(ds.get(), space.get(), &chunks) < 0) return none;
  const uint64_t rows = info.shape[0];
  if (chunk[0] == 0 || chunks != (rows + chunk[0] - 1) / chunk[0]) return none;  // all allocated
  std::vector<RawExtent> out;
  out.reserve(chunks);
  for (hsize_t i = 0; i < chunks; ++i) {
    hsize_t offset[2] = {0, 0};
    unsigned mask = 0;
    haddr_t addr = HADDR_UNDEF;
    hsize_t size = 0;
    if (H5Dget_chunk_info(ds.get(), space.get(), i, offset, &mask, &addr, &size) < 0) return none;
    if (mask != 0 || addr == HADDR_UNDEF || size != chunk[0] * cols * sizeof(T)) return none;
    const uint64_t first_row = offset[0];
    if (first_row >= rows || first_row % chunk[0] != 0) return none;
    out.push_back({addr, first_row * cols, std::min<uint64_t>(chunk[0], rows - first_row) * cols});
  }
  std::sort(out.begin(), out.end(), [](const RawExtent& a, const RawExtent& b) { return a.first < b.first; });
  uint64_t next = 0;  // the extents tile the elements exactly
  for (const RawExtent& e : out) {
    if (e.first != next) return none;
    next += e.count;
  }
  if (next != count) return none;
  return out;
}

template <h5::Scalar T>
std::vector<T> H5File::read_attribute(const std::string& object, const std::string& name) const {
  const std::string what = attr_name(object, name);
  Handle a = own(H5Aopen_by_name(id(), object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT),
                 Kind::kAttribute, path_, "cannot open " + what);
  Handle space = own(H5Aget_space(a.get()), Kind::kDataspace, path_, "cannot read " + what);
  Handle type = own(H5Aget_type(a.get()), Kind::kDatatype, path_, "cannot read " + what);
  const DataInfo info = describe(space.get(), type.get(), path_, what);
  if (info.type != class_of<T>()) {
    throw Error(what + " holds " + class_name(info.type) + " data, expected " +
                    class_name(class_of<T>()),
                {.file = path_});
  }
  std::vector<T> out(static_cast<size_t>(info.num_elements()));
  if (!out.empty()) {
    check(H5Aread(a.get(), memory_type<T>(), out.data()), path_, "cannot read " + what);
  }
  return out;
}

std::string H5File::read_string_attribute(const std::string& object,
                                          const std::string& name) const {
  std::vector<std::string> v = read_string_array_attribute(object, name);
  if (v.size() != 1) {
    throw Error(attr_name(object, name) + " holds " + std::to_string(v.size()) +
                    " strings, expected one",
                {.file = path_});
  }
  return std::move(v.front());
}

std::string H5File::read_string_dataset(const std::string& path) const {
  const std::string what = "dataset " + quoted(path);
  Handle ds = own(H5Dopen2(id(), path.c_str(), H5P_DEFAULT), Kind::kDataset, path_,
                  "cannot open " + what);
  Handle space = own(H5Dget_space(ds.get()), Kind::kDataspace, path_, "cannot read " + what);
  Handle type = own(H5Dget_type(ds.get()), Kind::kDatatype, path_, "cannot read " + what);
  const DataInfo info = describe(space.get(), type.get(), path_, what);
  if (info.type != TypeClass::kString || info.num_elements() != 1) {
    throw Error(what + " must hold one string", {.file = path_});
  }
  if (info.type_size == 0) {  // variable length
    Handle mtype = vlen_string_type(type.get(), path_);
    char* p = nullptr;
    check(H5Dread(ds.get(), mtype.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &p), path_,
          "cannot read " + what);
    std::string out = p != nullptr ? std::string(p) : std::string();
    check(H5Dvlen_reclaim(mtype.get(), space.get(), H5P_DEFAULT, &p), path_,
          "cannot free " + what);
    return out;
  }
  std::vector<char> buf(info.type_size, '\0');
  check(H5Dread(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()), path_,
        "cannot read " + what);
  return std::string(buf.begin(), std::find(buf.begin(), buf.end(), '\0'));
}

std::vector<std::string> H5File::read_string_array_attribute(const std::string& object,
                                                             const std::string& name) const {
  const std::string what = attr_name(object, name);
  Handle a = own(H5Aopen_by_name(id(), object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT),
                 Kind::kAttribute, path_, "cannot open " + what);
  Handle space = own(H5Aget_space(a.get()), Kind::kDataspace, path_, "cannot read " + what);
  Handle type = own(H5Aget_type(a.get()), Kind::kDatatype, path_, "cannot read " + what);
  const DataInfo info = describe(space.get(), type.get(), path_, what);
  if (info.type != TypeClass::kString) {
    throw Error(what + " holds " + std::string(class_name(info.type)) + " data, expected string",
                {.file = path_});
  }
  if (info.shape.size() > 1) {
    throw Error(what + " has rank " + std::to_string(info.shape.size()) + ", expected 0 or 1",
                {.file = path_});
  }
  return read_strings(a.get(), info, path_, what);
}

// ---------------------------------------------------------------------------
// Explicit instantiations for every h5::Scalar.

#define RVE_H5_INSTANTIATE(T)                                                                  \
  template void H5File::write_dataset<T>(const std::string&, const T*, uint64_t, uint64_t,     \
                                         const DatasetOptions&);                               \
  template void H5File::write_attribute<T>(const std::string&, const std::string&, const T*,   \
                                           size_t);                                            \
  template void H5File::write_attribute<T>(const std::string&, const std::string&, T);         \
  template void H5File::read_dataset<T>(const std::string&, T*, uint64_t) const;               \
  template std::vector<H5File::RawExtent> H5File::raw_extents<T>(const std::string&, uint64_t) const; \
  template std::vector<T> H5File::read_attribute<T>(const std::string&, const std::string&)    \
      const;

RVE_H5_INSTANTIATE(double)
RVE_H5_INSTANTIATE(float)
RVE_H5_INSTANTIATE(int8_t)
RVE_H5_INSTANTIATE(uint8_t)
RVE_H5_INSTANTIATE(int32_t)
RVE_H5_INSTANTIATE(uint32_t)
RVE_H5_INSTANTIATE(int64_t)
RVE_H5_INSTANTIATE(uint64_t)

#undef RVE_H5_INSTANTIATE

}  // namespace rve::io
